"""What a logged column or message field probably is: the names real loggers use.

``yawq inspect`` proposes a channel map from names (and, in
:mod:`yawq.inspect`, value ranges). A name is first taken apart:

- a unit in brackets or parentheses at the end (``yawRate[deg/s]``,
  ``Speed (km/h)``) or a unit token at the end (``VehSpd_kph``,
  ``steer_deg``, ``ay_g``, ``gyro_z_dps``);
- the rest split into lower-case words at separators and camel-case humps
  (``ayCGFilt`` → ``ay_cg_filt``, ``SW_pos`` → ``sw_pos``, ``LatAcc`` →
  ``lat_acc``);

then matched against patterns of the names real loggers use, in order of
preference (the rank): exact names before names that merely contain a word.
A name marked as filtered (``…Filt``, ``…_filtered``, ``…_lp``, ``…_smooth``)
ranks after its raw sibling, except for accelerations (a_y, yaw
acceleration), whose raw signals carry vibration or are differentiated gyro
noise: there the filtered copy ranks first (``yawq inspect`` keeps it only if
it does not lag the raw one).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

#: a unit token at the end of a name → (dimension → the unit yawq knows); a token that
#: means different things per dimension (``deg``: rad or deg/s) is resolved by the channel
UNIT_TOKENS: dict[str, dict[str, str]] = {
    "deg": {"angle": "deg", "rate": "deg/s", "angacc": "deg/s^2"},
    "degrees": {"angle": "deg", "rate": "deg/s", "angacc": "deg/s^2"},
    "rad": {"angle": "rad", "rate": "rad/s", "angacc": "rad/s^2"},
    "dps": {"rate": "deg/s"},
    "degps": {"rate": "deg/s"},
    "deg/s": {"rate": "deg/s"},
    "°/s": {"rate": "deg/s"},
    "degs": {"rate": "deg/s"},
    "rps": {"rate": "rad/s"},
    "radps": {"rate": "rad/s"},
    "rad/s": {"rate": "rad/s"},
    "rads": {"rate": "rad/s"},
    "deg/s2": {"angacc": "deg/s^2"},
    "deg/s^2": {"angacc": "deg/s^2"},
    "deg/s²": {"angacc": "deg/s^2"},
    "rad/s2": {"angacc": "rad/s^2"},
    "rad/s^2": {"angacc": "rad/s^2"},
    "rad/s²": {"angacc": "rad/s^2"},
    "kph": {"speed": "km/h"},
    "kmh": {"speed": "km/h"},
    "km/h": {"speed": "km/h"},
    "mph": {"speed": "mph"},
    "mps": {"speed": "m/s"},
    "m/s": {"speed": "m/s"},
    "ms": {"speed": "m/s", "time": "ms"},
    "g": {"accel": "g"},
    "mps2": {"accel": "m/s^2"},
    "mss": {"accel": "m/s^2"},
    "ms2": {"accel": "m/s^2"},
    "m/s2": {"accel": "m/s^2"},
    "m/s^2": {"accel": "m/s^2"},
    "m/s²": {"accel": "m/s^2"},
    "n": {"force": "N"},
    "kn": {"force": "kN"},
    "s": {"time": "s"},
    "sec": {"time": "s"},
    "us": {"time": "us"},
    "ns": {"time": "ns"},
}
#: channels whose filtered copy is preferred to the raw one (noisy accelerations)
PREFER_FILTERED = ("ay", "yaw_acc")
#: words that mark a filtered copy of a signal
FILTERED_WORDS = ("filt", "filtered", "lp", "lpf", "smooth", "smoothed")

#: (pattern on the split name, channel), in order of preference; the first
#: match gives the channel, its position the rank
PATTERNS: list[tuple[str, str]] = [
    (r"^(t|ts|time|timestamp|time_?stamp|stamp|secs?|seconds|elapsed|zeit|time_s)$", "time"),
    (r"^(delta|steer|steer_angle|steering_angle)_(rear|r)$", "steer_rear"),
    (r"^(delta|steer|steer_angle|steering_angle)_fl$", "steer_fl"),
    (r"^(delta|steer|steer_angle|steering_angle)_fr$", "steer_fr"),
    (r"^(steering_wheel(_angle|_pos|_position)?|sw|swa|sw_pos|sw_angle|sw_ang|st_whl_ang"
     r"|hand_wheel(_angle)?|steer_wheel(_angle)?|steering_wheel_ang)$", "steering_wheel"),
    (r"^(delta|steer|steer_angle|steering_angle|road_wheel_angle|wheel_angle|steering"
     r"|delta_f|steer_f|front_steer|steer_front|tire_angle|steering_tire_angle)$", "steer"),
    (r"^(u|vx|v_x|speed|speedo|vel|velocity|velocity_x|vel_x|forward_velocity|v_long|vlong"
     r"|long_vel|veh_spd|vehicle_speed|veh_speed|spd|ground_speed|gps_speed|vx_cg"
     r"|longitudinal_velocity|speed_x)$", "u"),
    (r"^(v|vy|v_y|velocity_y|vel_y|lateral_velocity|v_lat|vlat|lat_vel|vy_cg|speed_y)$", "v"),
    (r"^(yaw_rate|yawrate|r|wz|w_z|gyro_z|gyr_z|gz|omega_z|ang_vel_z|angular_velocity_z"
     r"|heading_rate|yaw_vel|yaw_velocity|psi_dot|psidot|yaw_rate_cg)$", "yaw_rate"),
    (r"^(yaw_acc|yaw_ang_acc|yaw_accel|yaw_acceleration|yaw_angular_acceleration|r_dot"
     r"|rdot|psi_ddot)$", "yaw_acc"),
    (r"^(ay|a_y|acc_y|accel_y|acceleration_y|lat_acc|lat_accel|lateral_acc|lateral_accel"
     r"|lateral_acceleration|acc_lat|a_lat|alat|ay_cg|linear_acceleration_y|accy)$", "ay"),
    (r"^(fy_front|fyf|fy_f|front_fy|force_y_front|fy_front_axle)$", "fy_front"),
    (r"^(fy_rear|fyr|fy_r|rear_fy|force_y_rear|fy_rear_axle)$", "fy_rear"),
    (r"^(beta|side_slip|sideslip|slip_angle|beta_cg|body_slip)$", "beta"),
    # names that merely contain a word, after every exact name
    (r"steering_?wheel|hand_?wheel|^sw_", "steering_wheel"),
    (r"(^|_)(steer|delta)(_|$)", "steer"),
    (r"yaw_?rate|gyro_z", "yaw_rate"),
    (r"yaw_?(ang_?)?acc", "yaw_acc"),
    (r"(^|_)(ay|lat_?acc|accel_?y|acc_?y)(_|$)", "ay"),
    (r"(^|_)(vx|speed|speedo|velocity_x)(_|$)", "u"),
    (r"(^|_)vy(_|$)", "v"),
    (r"(fy|force_y).*front|front.*(fy|force_y)", "fy_front"),
    (r"(fy|force_y).*rear|rear.*(fy|force_y)", "fy_rear"),
    (r"(^|_)beta(_|$)|side_?slip|slip_angle_(cog|cg)(_|$)|(cog|cg|body|vehicle)_slip", "beta"),
]  # fmt: skip
_COMPILED = [(re.compile(p), ch) for p, ch in PATTERNS]
_BRACKET = re.compile(r"\s*[\[(]\s*([^\])]+?)\s*[\])]\s*$")
_HUMP = re.compile(r"(?<=[a-z0-9])(?=[A-Z])|(?<=[A-Z])(?=[A-Z][a-z])")
_SEP = re.compile(r"[\s_.\-/:]+")


@dataclass(frozen=True)
class Name:
    """A name taken apart."""

    words: tuple[str, ...]  # lower case, unit and filter words removed
    unit: str | None  # the unit text found at the end (``deg``, ``km/h``), lower case
    filtered: bool  # a filtered copy (``…Filt``)

    @property
    def base(self) -> str:
        """The words joined by ``_``."""
        return "_".join(self.words)


def split_name(name: str) -> Name:
    """``yawRateFilt[deg/s]`` → words (yaw, rate), unit deg/s, filtered."""
    text = name.strip()
    unit = None
    m = _BRACKET.search(text)
    if m:
        unit, text = m.group(1).strip().lower(), text[: m.start()]
    parts = [p for p in _SEP.split(text) if p]
    if unit is None and len(parts) > 1 and parts[-1].lower() in UNIT_TOKENS:  # before humps: kN
        unit = parts.pop().lower()
    words = [w.lower() for part in parts for w in _HUMP.split(part) if w]
    filtered = False
    while len(words) > 1 and (words[-1] in FILTERED_WORDS or words[-1] in UNIT_TOKENS):
        if words[-1] in FILTERED_WORDS:
            filtered = True
        elif unit is None:
            unit = words[-1]
        else:
            break
        words.pop()
    return Name(tuple(words), unit, filtered)


def channel_of(name: str) -> tuple[int, str] | None:
    """(rank, channel) a name probably is, or None; a lower rank is a better match."""
    parts = split_name(name)
    base = parts.base
    for rank, (pat, channel) in enumerate(_COMPILED):
        if pat.search(base):
            penalty = 0
            if parts.filtered != (channel in PREFER_FILTERED):
                penalty = 1
            return 2 * rank + penalty, channel
    return None


def unit_of(name: str, dimension: str) -> str | None:
    """The unit a name's suffix gives for a channel of ``dimension``, or None."""
    unit = split_name(name).unit
    if unit is None:
        return None
    return UNIT_TOKENS.get(unit.replace(" ", ""), {}).get(dimension)
