"""The simulated test cars the noisy-drive benchmarks share: label → (vehicle, the
steer input of :func:`yawq.testing.random_drive`)."""

from __future__ import annotations

from yawq.samples import table1_vehicle
from yawq.vehicle import Vehicle

SMALL_CAR = Vehicle(
    mass=1000.0, yaw_inertia=1300.0, a=1.0, b=1.5, cf=50000.0, cr=55000.0,
    name="small car, a = 1.0 m, b = 1.5 m, under-steer",
)  # fmt: skip
CARS: dict[str, tuple[Vehicle, str]] = {
    "T1 under": (table1_vehicle("under"), "bandlimited"),
    "T1 over": (table1_vehicle("over"), "bandlimited"),
    "small under": (SMALL_CAR, "bandlimited"),
    "T1 under, corners": (table1_vehicle("under"), "corners"),
}
