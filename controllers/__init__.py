"""Active suspension controllers for the truck (LQR, H-infinity, MPC).

Controllers drive the actuator forces that :class:`suspension.TruckModel`
takes as inputs (by default in parallel with the pneumatic springs 13 and 23).
They use the plant in ``suspension``; the runs in ``scenarios`` use them.
"""
