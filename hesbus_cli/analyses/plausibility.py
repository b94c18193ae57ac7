"""Results that should not be trusted blindly: plausibility warnings on a run.

``result_warnings(result)`` warns (``errors.warn``) where a run's figures mean less
than they seem: the bus fell behind the cycle (it did not drive the cycle it is
credited with), or a hybrid's storage did not end where it began (its engine fuel
holds energy borrowed from, or lent to, the storage).  The inputs' warnings come
from the loaders (``loader.vehicle_files``, ``io.cycle_files``).
"""

from __future__ import annotations

import numpy as np

from hesbus_cli.errors import warn

SPEED_ERROR_KMH = 1.0       # a bus that misses the trace by more is not driving the cycle
SOC_CHANGE = 0.01           # a battery ending more than one point of SOC off where it began
PRESSURE_CHANGE_BAR = 1.0   # an accumulator more than 1 bar off (the cyclic steady state's tolerance)


def result_warnings(result) -> None:
    """Warn of a run's speed-following error and of its storages' drift."""
    who = f"{result.vehicle} on {result.cycle}"
    err = np.abs(result.speed_error_kmh)
    if err.size and float(np.max(err)) > SPEED_ERROR_KMH:
        i = int(np.argmax(err))
        late = int(np.count_nonzero(err > SPEED_ERROR_KMH))
        warn("speed_not_followed",
             f"{who}: the bus misses the trace by up to {err[i]:.2f} km/h (at {result.time_s[i]:g} s, "
             f"target {result.target_speed[i] * 3.6:.1f} km/h; {late} samples more than "
             f"{SPEED_ERROR_KMH:g} km/h off): it cannot drive this cycle as given, and its figures "
             "are for the cycle it drove", where="max_speed_error_kmh")
    if result.powertrain == "battery_electric":
        return      # a battery-electric bus's figures are its battery's change
    for trace in result.storages.values():
        start, end = float(trace.level[0]), float(trace.level[-1])
        if trace.kind == "battery" and abs(end - start) > SOC_CHANGE:
            warn("storage_end_differs",
                 f"{who}: the battery {trace.name!r} ends at SOC {end:.3f}, not where it began "
                 f"({start:.3f}): the engine fuel holds {'energy borrowed from' if end < start else 'energy stored in'} "
                 "the battery (equivalent fuel counts it; charge balancing removes it)", where="soc_final")
        elif trace.kind == "accumulator" and abs(end - start) > PRESSURE_CHANGE_BAR * 1e5 * (1 + 1e-9):
            warn("storage_end_differs",
                 f"{who}: the accumulator {trace.name!r} ends at {end / 1e5:.1f} bar, not where it began "
                 f"({start / 1e5:.1f} bar): the engine fuel holds energy "
                 f"{'borrowed from' if end < start else 'stored in'} it (never credited: see "
                 "accumulator_energy_change_kwh)", where="pressure_final_bar")
