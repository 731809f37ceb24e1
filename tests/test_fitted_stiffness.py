"""The rear cornering stiffness identified from a log without V (``yawq.lateral``) is
used only when it can be trusted: a fit that explains too little of the rear-axle
response (a car driven at 4-6 m/s with little cornering) or a C_r that is no tyre's
(per static rear axle load, so a 1:10 car is judged like a full-size one) refuses the
log with one line saying why and to give ``cr``; a good fit is still used; the
vehicle file's ``cr`` is compared with the log's own only when that fit is good; and
the advice works when followed (``cr`` alone is a valid vehicle file).
"""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from yawq.channels import G
from yawq.errors import InputError
from yawq.lateral import CR_PER_LOAD, MIN_FIT_R2, estimate_lateral_velocity
from yawq.outputs.logs import write_log
from yawq.samples import table1_vehicle
from yawq.signals import Signals
from yawq.testing import Drive, random_drive
from yawq.vehicle import Vehicle, load_vehicle

from .conftest import invoke, one_error_line, vehicle_toml

UNDER, OVER = table1_vehicle("under"), table1_vehicle("over")
NO_CR = replace(UNDER, cf=None, cr=None)


def without_v(sig: Signals) -> Signals:
    return replace(sig, channels={k: x for k, x in sig.channels.items() if k != "v"})


def found(pattern: str, text: str) -> str:
    """The first group of ``pattern`` in ``text`` (which must match)."""
    m = re.search(pattern, text)
    assert m is not None, text
    return m.group(1)


def rear_load(car: Vehicle) -> float:
    return car.mass * G * car.a / car.wheelbase


def car_file(path: Path, car: Vehicle, **stiffness: float) -> Path:
    """A vehicle file of ``car`` with only the given stiffnesses (cf, cr)."""
    lines = [ln for ln in vehicle_toml(car).splitlines() if not ln.startswith(("cf", "cr"))]
    lines += [f"{k} = {x!r}" for k, x in stiffness.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def slow_drive() -> Drive:
    """The under-steering Table 1 car driven at 4-6 m/s, |a_y| ≤ 2 m/s², with the test
    car's sensor noise: the fit explains R² ≈ 0.39 and gives C_r ≈ 75,000 N/rad
    against the true 60,000."""
    return random_drive(UNDER, duration=60.0, seed=4, speed_range=(4.0, 6.0), ay_max=2.0)


def tyre_log(car: Vehicle, c_r: float, u0: float = 25.0) -> Signals:
    """A log whose rear axle follows α_r = F_yr/C_r exactly (forces logged, analytic
    derivatives): V = b·r − U·F_yr/C_r, a_y = V̇ + U·r. The fit is perfect (R² = 1),
    so only the value of C_r can be wrong."""
    t = np.arange(0, 120, 0.01)
    f_zr = rear_load(car)

    def sines(parts: list[tuple[float, float, float]]) -> tuple[np.ndarray, np.ndarray]:
        x = sum(amp * np.sin(w * t + p) for amp, w, p in parts)
        dx = sum(amp * w * np.cos(w * t + p) for amp, w, p in parts)
        return np.asarray(x), np.asarray(dx)

    u, du = sines([(0.12 * u0, 0.11, 0.0)])
    u = u + u0
    r, dr = sines([(0.2, 1.3, 0.2), (0.1, 0.4, 1.0)])
    f, df = sines([(0.3 * f_zr, 1.1, 0.0), (0.15 * f_zr, 0.5, 2.0), (0.05 * f_zr, 3.0, 0.7)])
    ay = car.b * dr - (du * f + u * df) / c_r + u * r
    ch = {"steer": 0.02 + 0 * t, "u": u, "yaw_rate": r, "ay": ay,
          "fy_front": car.mass * ay - f, "fy_rear": f}  # fmt: skip
    return Signals(t, ch, source="<tyre log>")


# -- a poor fit ------------------------------------------------------------------------


def test_a_poor_fit_at_low_speed_is_not_used(slow_drive: Drive) -> None:
    """Used, this C_r moves the verdict; refused, the error gives the R², the threshold
    and what to put in the vehicle file."""
    with pytest.raises(InputError) as err:
        estimate_lateral_velocity(without_v(slow_drive.logged), NO_CR)
    text = str(err.value)
    r2 = float(found(r"R² = ([0-9.]+)", text))
    assert r2 < MIN_FIT_R2 - 0.2, text
    assert f"below {MIN_FIT_R2:g}" in text
    assert "not usable" in text and "give cr in [vehicle]" in text and "or map v" in text
    f_zr = rear_load(UNDER)
    assert f"m·g·a/l = {f_zr:.0f} N, i.e. {10 * f_zr:.0f}-{20 * f_zr:.0f}" in text


def test_the_cli_refuses_it_in_one_line_and_the_advice_works(
    tmp_path: Path, slow_drive: Drive
) -> None:
    """Exit 2, one line; following it (cr alone, the lower figure it gives) the same log
    is analysed with the file's C_r, and the poor fit suggests nothing about it."""
    log = tmp_path / "slow.csv"
    write_log(without_v(slow_drive.logged), log)
    line = one_error_line(invoke("analyse", log, "--vehicle", car_file(tmp_path / "a.toml", UNDER),
                                 "--no-write"))  # fmt: skip
    assert "R² = " in line and "give cr in [vehicle]" in line
    low = float(found(r"i\.e\. ([0-9]+)-", line))
    res = invoke("analyse", log, "--vehicle", car_file(tmp_path / "b.toml", UNDER, cr=low),
                 "--no-write", "--json")  # fmt: skip
    assert res.exit_code == 0, res.output
    assert f"C_r = {low:.0f} N/rad" in res.stderr and "from the vehicle file" in res.stderr
    assert "suggests C_r" not in res.output


def test_cr_alone_is_a_valid_vehicle_file_and_cf_alone_is_not(tmp_path: Path) -> None:
    car = load_vehicle(car_file(tmp_path / "cr.toml", UNDER, cr=60000.0))
    assert car.cr == 60000.0 and car.cf is None and car.k_us is None and car.rho is None
    res = invoke("analyse", tmp_path / "none.csv", "--vehicle",
                 car_file(tmp_path / "cf.toml", UNDER, cf=52500.0))  # fmt: skip
    line = one_error_line(res)
    assert "vehicle.cf needs cr as well" in line and "cr alone" in line


# -- a value that is no tyre's ---------------------------------------------------------


@pytest.mark.parametrize("per_load", [1.0, 100.0])
def test_a_perfect_fit_outside_the_physical_range_is_not_used(per_load: float) -> None:
    """R² = 1, but C_r / (m·g·a/l) = 1 or 100 per rad: no tyre (passenger and race tyres
    give about 10-30); the error names the value and the range."""
    c_r = per_load * rear_load(UNDER)
    with pytest.raises(InputError) as err:
        estimate_lateral_velocity(tyre_log(NO_CR, c_r), NO_CR)
    text = str(err.value)
    lo, hi = CR_PER_LOAD
    assert f"is {per_load:.3g} per rad of the rear axle load" in text, text
    assert f"outside the {lo:g}-{hi:g} of tyres" in text and "give cr in [vehicle]" in text
    # with cr in the file the same log is analysed, and the fit suggests nothing
    given = estimate_lateral_velocity(tyre_log(NO_CR, c_r), replace(NO_CR, cr=60000.0))
    assert given.tyre.source == "from the vehicle file" and given.warnings == []


def test_the_range_is_scale_free() -> None:
    """A 1:10 car (mass / 1000, lengths / 10) with a cornering coefficient of 10 per rad
    has its C_r identified and used, as the full-size car's is."""
    small = Vehicle(mass=1.3, yaw_inertia=2000.0 * 1e-5, a=0.12, b=0.14)
    c_r = 10.0 * rear_load(small)
    est = estimate_lateral_velocity(tyre_log(small, c_r, u0=8.0), small)
    assert est.tyre.source == "identified from the log"
    assert est.tyre.c_r == pytest.approx(c_r, rel=1e-3)


# -- a good fit ------------------------------------------------------------------------


@pytest.mark.parametrize(("car", "seed"), [(UNDER, 11), (OVER, 12)])
def test_a_good_fit_is_still_used(car: Vehicle, seed: int) -> None:
    """The noisy drives of the lateral tests (10-18 m/s) fit with R² ≥ 0.95 and a C_r
    per rear axle load of 4.9-10.4 per rad: used, and within 5 % of the truth."""
    d = random_drive(car, duration=60.0, seed=seed)
    free = replace(car, cf=None, cr=None)
    est = estimate_lateral_velocity(without_v(d.logged), free)
    assert est.tyre.source == "identified from the log"
    assert est.identified is not None and est.identified.r2 > MIN_FIT_R2 + 0.2
    assert est.tyre.c_r == pytest.approx(car.cr, rel=0.05)


def test_a_good_fit_far_from_the_file_still_warns() -> None:
    """With a good fit the mismatch with the vehicle file's cr is worth its warning."""
    d = random_drive(UNDER, duration=60.0, seed=11)
    est = estimate_lateral_velocity(without_v(d.logged), replace(UNDER, cr=120000.0))
    assert est.tyre.c_r == 120000.0
    assert len(est.warnings) == 1
    assert est.warnings[0].startswith("the log's rear-axle response suggests C_r ≈ 6")
    assert est.identified is not None and est.identified.to_dict()["r2_of_the_log"] > 0.9
