"""The imported arm's tuck: the group state free of self-collision whose TCP stays nearest the footprint.

Part of :func:`arplace_drake.robot.geometry.measure` (``p`` is its plant of the copy, with a
context and the contacts at it).
"""

from __future__ import annotations

import numpy as np

from arplace_drake.errors import ConfigError

# Group-state names preferred as the tuck, in order, among states that keep the TCP as near the base.
TUCK_PREFERENCE = ("tuck", "stow", "transport", "home", "ready", "rest")
# The tuck's name when the SRDF gives the arm no group state.
NO_STATE = "(none)"


def choose_tuck(p, arm, base_link: str, fp, fingers: dict, asked: str):
    """(tuck, note, pairs in contact there) from the arm's group states (see the module docstring)."""
    plant = p.plant
    joints = [plant.GetJointByName(j) for j in arm.joints]
    lo = np.array([j.position_lower_limits()[0] for j in joints])
    hi = np.array([j.position_upper_limits()[0] for j in joints])
    states = dict(arm.states)
    if asked and asked not in states:
        raise ConfigError(
            f"--tuck {asked}: no group state of arm {arm.name} has that name (its: {', '.join(states) or 'none'})"
        )
    if asked:
        states = {asked: states[asked]}
    if not states:
        states = {NO_STATE: list(np.clip(0.0, lo, hi))}
    tcp = plant.GetFrameByName(f"{arm.name}_arplace_tcp")
    base = plant.GetBodyByName(base_link).body_frame()
    scored = []
    for k, (name, q) in enumerate(states.items()):
        if not np.all((lo - 1e-9 <= q) & (q <= hi + 1e-9)):
            continue
        values = dict(zip(arm.joints, q))
        p.set({**fingers, **values, **{f: m * values[d] + o for f, (d, m, o) in arm.mimic.items()}})
        touching = p.contacts()
        x, y = plant.CalcRelativeTransform(p.ctx, base, tcp).translation()[:2]
        beyond = max(0.0, x - fp[1], fp[0] - x, y - fp[3], fp[2] - y)
        preference = (
            TUCK_PREFERENCE.index(name.lower()) if name.lower() in TUCK_PREFERENCE else len(TUCK_PREFERENCE) + k
        )
        scored.append((bool(touching), round(beyond, 3), preference, name, list(q), touching))
    if not scored:
        raise ConfigError(f"arm {arm.name}: no group state of the arm lies within its joint limits; give --tuck")
    scored.sort(key=lambda s: s[:3])
    _, beyond, _, name, q, touching = scored[0]
    others = [s[3] for s in scored[1:]]
    note = (
        (
            "no SRDF group_state covers the arm: zero, clipped to the joint limits"
            if name == NO_STATE
            else f"SRDF group_state {name}"
        )
        + (f" (of {', '.join([name, *others])})" if others else "")
        + (f": its TCP {beyond * 100:.0f} cm beyond the footprint, the nearest" if others else "")
    )
    return q, note + ".", touching
