"""The single mapping mistakes looked for (:data:`MISTAKES`: a flipped sign, a unit,
a steering ratio, a wrong axis, channels flipped together), what each does to every
fitted slope, and :func:`explain`: the mistakes that explain every fit, one channel
wrong preferred, a wrong axis the explanation of last resort."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from .limits import DEG, MAX_ROAD_WHEEL, G
from .relations import Fit


@dataclass(frozen=True)
class Mistake:
    """One mapping mistake on one channel and what it does to the channel's values."""

    channel: str
    kind: Literal["sign", "unit", "ratio", "axis"]
    lo: float  # the channel reads lo..hi times its true value (axis: unrelated)
    hi: float
    what: str  # e.g. "logged in deg/s but read as rad/s"
    fix: str  # e.g. 'set unit = "deg/s" in {where}'
    also: tuple[str, ...] = ()  # channels flipped together with it (an IMU upside down)

    @property
    def channels(self) -> tuple[str, ...]:
        """Every channel the mistake changes."""
        return (self.channel, *self.also)

    def power(self, fit: Fit) -> int:
        """How the fit's slope scales with the mistake's factor."""
        return sum(fit.powers.get(c, 0) for c in self.channels)


_SIGN = "set sign = -1 in {where}"
_TOGETHER = "flipped together, as by a yaw axis pointing down"
_UPSIDE_DOWN = "flipped together, as by an IMU mounted upside down (z down)"

#: the single mistakes looked for (the steer ratio is any factor 6-5000)
MISTAKES: tuple[Mistake, ...] = (
    Mistake("steer", "sign", -1.0, -1.0, "flipped (opposite sign to the yaw rate)", _SIGN),
    Mistake("steer", "ratio", 6.0, 5000.0, "", 'set unit = "deg" or a steering ratio in {where}'),
    Mistake("steer", "ratio", 1 / 100, 1 / 4, "", ""),  # too small: a ratio applied twice, rad as deg
    Mistake("u", "unit", 3.6, 3.6, "logged in km/h but read as m/s", 'set unit = "km/h" in {where}'),
    Mistake("v", "sign", -1.0, -1.0, "flipped (V̇ opposite to a_y − u·r)", _SIGN),
    Mistake("yaw_rate", "sign", -1.0, -1.0, "flipped", _SIGN),
    Mistake("yaw_rate", "unit", 1 / DEG, 1 / DEG, "logged in deg/s but read as rad/s",
            'set unit = "deg/s" in {where}'),
    Mistake("yaw_rate", "unit", DEG, DEG, "logged in rad/s but converted from deg/s",
            'remove unit = "deg/s" from {where}'),
    Mistake("yaw_rate", "axis", 0.0, 0.0, "not the yaw axis (another gyro axis?)",
            "map the gyro's z axis in {where}"),
    Mistake("ay", "sign", -1.0, -1.0, "flipped (opposite sign to u·r)", _SIGN),
    Mistake("ay", "unit", 1 / G, 1 / G, "logged in g but read as m/s²", 'set unit = "g" in {where}'),
    Mistake("ay", "axis", 0.0, 0.0, "", ""),  # message made from the evidence
    Mistake("yaw_acc", "sign", -1.0, -1.0, "flipped (opposite sign to ṙ)", _SIGN),
    Mistake("yaw_acc", "unit", 1 / DEG, 1 / DEG, "logged in deg/s² but read as rad/s²",
            'set unit = "deg/s^2" in {where}'),
    Mistake("fy_front", "sign", -1.0, -1.0, "flipped (opposite sign to a_y)", _SIGN),
    Mistake("fy_front", "unit", 1e-3, 1e-3, "logged in kN but read as N", 'set unit = "kN" in {where}'),
    Mistake("fy_rear", "sign", -1.0, -1.0, "flipped (opposite sign to a_y)", _SIGN),
    Mistake("fy_rear", "unit", 1e-3, 1e-3, "logged in kN but read as N", 'set unit = "kN" in {where}'),
    Mistake("yaw_rate", "sign", -1.0, -1.0, _TOGETHER, _SIGN, ("yaw_acc",)),
    Mistake("yaw_rate", "unit", 1 / DEG, 1 / DEG, "both logged in degrees but read as radians",
            'set unit = "deg/s" in [channels.yaw_rate] and unit = "deg/s^2" in '
            "[channels.yaw_acc]", ("yaw_acc",)),
    Mistake("ay", "sign", -1.0, -1.0, _UPSIDE_DOWN, _SIGN, ("yaw_rate",)),
    Mistake("ay", "sign", -1.0, -1.0, _UPSIDE_DOWN, _SIGN, ("yaw_rate", "yaw_acc")),
)  # fmt: skip


def _scaled(band: tuple[float, float], lo: float, hi: float, power: int) -> tuple[float, float]:
    """The slopes a correct ``band`` becomes when a channel reads lo..hi times true."""
    if power == 0:
        return band
    if lo < 0:  # a flip: -1 to an odd power
        return (-band[1], -band[0]) if power % 2 else band
    if power > 0:
        return (band[0] * lo, band[1] * hi)
    return (band[0] / hi, band[1] / lo)


def consistent(fit: Fit, m: Mistake | None) -> bool:
    if fit.state == "skip" or (m is not None and set(m.channels) & set(fit.blind)):
        return True
    if fit.key == "ay_udot":  # a_y follows U̇: only the longitudinal axis taken for it
        return m is not None and m.channel == "ay" and m.kind == "axis"
    p = 0 if m is None else m.power(fit)
    if m is not None and m.kind == "axis" and p:
        return fit.state == "uncorrelated"  # a channel of the wrong axis fits nothing
    if fit.state == "uncorrelated":
        return False
    if m is not None and m.kind == "ratio" and p:
        lo, hi = m.lo, m.hi  # a factor, whatever the correct slope
    else:
        lo, hi = fit.band if m is None else _scaled(fit.band, m.lo, m.hi, p)
    return lo <= fit.value <= hi


def steer_big(facts: dict[str, float], fitted: list[Fit]) -> bool:
    """|δ| beyond any road-wheel angle, when no Ackermann fit says otherwise."""
    ack = [f for f in fitted if f.key == "steer_r" and f.state != "skip"]
    return not ack and facts.get("steer_p99", 0.0) > MAX_ROAD_WHEEL


def explain(fitted: list[Fit], facts: dict[str, float], have: set[str]) -> list[Mistake] | None:
    """The single mistakes that explain every fit: [] if the map is consistent,
    None if no single mistake does (then there are several)."""
    big = steer_big(facts, fitted)
    if not big and all(consistent(f, None) for f in fitted):
        return []
    found = []
    for m in MISTAKES:
        if not set(m.channels) <= have or (
            big and not (m.channel == "steer" and m.kind == "ratio")
        ):
            continue
        if not all(consistent(f, m) for f in fitted):
            continue
        if m.kind == "axis" and not any(
            (f.state == "uncorrelated" or f.key == "ay_udot") and f.powers.get(m.channel)
            for f in fitted
        ):
            continue
        found.append(m)
    if any(not m.also for m in found):  # one channel wrong is likelier than several,
        # unless only the channels flipped together keep a_y ≈ u·r (a steer flipped or an
        # IMU upside down: without v nothing tells them apart, and both are named)
        found = [m for m in found if not m.also or m.channel == "ay"]
    imu = [m for m in found if m.also and m.channel == "ay"]
    if len(imu) > 1:  # an IMU upside down flips every channel of it that is logged
        found = [m for m in found if m not in imu or len(m.also) == max(len(x.also) for x in imu)]
    if any(m.kind != "axis" for m in found):  # a wrong axis is the explanation of last resort
        found = [m for m in found if m.kind != "axis"]
    return found or None
