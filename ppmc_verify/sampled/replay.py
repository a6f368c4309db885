"""Replays of the sampled map's states in ``simulate``: initial-state scenarios and the map's state of a run.

A counterexample of the map is believed only once verified exactly; its replay shows the same behaviour in the
simulator (:func:`ppmc_verify.sim.simulate.simulate`), the code that is not the map.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def states_from_run(pwa: Any, run: Any) -> np.ndarray:
    """The map's state z_k at every sample of a ``simulate`` run (shape (n+1 samples, dim)).

    x1 = e, x2 = e', w_meas = the backward difference (x2(0) at k = 0), d_hat, the previous
    command (0 before the first sample) and its saturation -- as the simulator holds them.
    """
    h = pwa.h
    w_meas = np.concatenate([[run.e_dot[0]], np.diff(run.e) / h])
    u_prev = np.concatenate([[0.0], run.u_cmd[:-1]])
    cols = {"x1": run.e, "x2": run.e_dot, "w_meas": w_meas, "d_hat": run.d_hat, "u_prev": u_prev,
            "u_prev_sat": np.clip(u_prev, -pwa.params.i_max, pwa.params.i_max)}
    return np.column_stack([cols[s] for s in pwa.states])


def replay_scenario(x1: float, x2: float, *, start: float = 10.0, duration: float = 2.0, name: str = "sampled-replay"):
    """A scenario on the asymptotic envelope (late start, no load) from error (x1, x2) [rad, rad/s].

    With the reference at rest (:func:`at_rest_gainset`) theta = x1 and omega = x2; at
    t >= 10 s the p_i and eps of the paper's gain set equal their limits to double precision.
    """
    from ppmc_verify.sim.scenarios import LoadProfile, Scenario

    return Scenario(name=name, duration=duration, load=LoadProfile(starts=(0.0,), texts=("0",)), theta0=x1,
                    omega0=x2, start_time=start, description="replay on the asymptotic envelope (no load)")


def scenario_toml(x1: float, x2: float, *, start: float = 10.0, duration: float = 2.0,
                  name: str = "sampled-replay") -> str:
    """The replay scenario as a TOML file (``ppmc-verify simulate --case FILE``)."""
    return (f'name = "{name}"\nduration = {duration!r}\nstart = {start!r}\n[initial]\ntheta = {x1!r}\n'
            f'omega = {x2!r}\n[[load]]\nfrom = 0.0\ntorque = "0"\n')


__all__ = ["states_from_run", "replay_scenario", "scenario_toml"]
