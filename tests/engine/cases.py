"""Small cases built in code for the engine tests."""

from __future__ import annotations

import copy
import math

from engine.case import Case, apply_overrides, case_from_dict
from engine.presets import preset_dict


def tank_2d(dp=0.02, depth=0.3, width=0.6, height=0.5, boundary="dbc", end=1.0, probes=(),
            sound_speed=None, **physics) -> Case:
    """Still water in a closed-bottom 2D tank."""
    data = {
        "name": "tank2d", "dimension": 2,
        "resolution": {"dp": dp, "h_over_dp": 2.0},
        "domain": {"min": [-0.1, -0.1], "max": [width + 0.1, height + 0.2]},
        "geometry": {"fluid": [{"type": "box", "min": [0, 0], "max": [width, depth]}],
                     "solids": [{"type": "tank", "min": [0, 0], "max": [width, height]}]},
        "physics": {"boundary": boundary, **physics},
        "time": {"end": end, "output_interval": end / 2, "probe_interval": end / 20},
        "probes": list(probes),
    }
    if sound_speed:
        data["fluid"] = {"sound_speed": sound_speed}
    return case_from_dict(data)


def rolling_tank(boundary="mdbc", dp=0.025, h_over_dp=1.0, period=0.1, **extra) -> Case:
    """A closed tank 0.2 m x 0.15 m with water 0.05 m deep, rolling 20 degrees about its bottom
    centre with ``period``; ``extra`` (probes, domain) is merged into the case."""
    return case_from_dict({
        "name": "roll", "dimension": 2, "resolution": {"dp": dp, "h_over_dp": h_over_dp},
        "geometry": {"fluid": [{"type": "box", "min": [-0.1, 0.0], "max": [0.1, 0.05]}],
                     "solids": [{"type": "tank", "min": [-0.1, 0.0], "max": [0.1, 0.15],
                                 "open": [], "motion": {
                                     "type": "rotation", "axis_point": [0.0, 0.0],
                                     "sinusoid": {"amplitude": 20.0, "period": period}}}]},
        "physics": {"boundary": boundary},
        "time": {"end": 1.0, "output_interval": 1.0, "probe_interval": 0.01}, **extra})


def free_block(dim=2, dp=0.02, size=0.2, c0=10.0, **physics) -> Case:
    """A fluid block with no walls and no gravity in a large domain."""
    lo, hi = [0.0] * dim, [size] * dim
    data = {
        "name": "block", "dimension": dim,
        "resolution": {"dp": dp, "h_over_dp": 2.0},
        "domain": {"min": [-1.0] * dim, "max": [1.0 + size] * dim},
        "gravity": [0.0] * dim,
        "fluid": {"sound_speed": {"c0": c0}},
        "geometry": {"fluid": [{"type": "box", "min": lo, "max": hi}], "solids": []},
        "physics": physics,
        "time": {"end": 1.0, "output_interval": 1.0, "probe_interval": 1.0},
    }
    return case_from_dict(data)


def preset(name: str, **overrides) -> Case:
    return case_from_dict(apply_overrides(copy.deepcopy(preset_dict(name)), overrides))


def tamper_at(step, change):
    """A ``should_stop`` hook that calls ``change(backend)`` once, before ``step``; put the
    simulation in ``box["sim"]`` before running it."""
    box = {}

    def hook():
        sim = box["sim"]
        if sim.step == step:
            change(sim.backend)
        return False
    return box, hook


def geometry_stress(boundary="mdbc", dp=0.01, plate=0.04, end=1.0) -> Case:
    """A 2D dam break across a raised bed with a 20-degree V-notch, over a vertical plate
    ``plate`` thick, up a 30-degree slope and over the open top of the tank's right wall: every
    shape where fluid has got inside mDBC solids."""
    notch_x, notch_depth = 0.6, 0.05
    half = notch_depth * math.tan(math.radians(10.0))
    bed = [[0.0, 0.0], [1.6, 0.0], [1.6, 0.1], [notch_x + half, 0.1],
           [notch_x, 0.1 - notch_depth], [notch_x - half, 0.1], [0.0, 0.1]]
    slope_top = 0.1 + 0.4 * math.tan(math.radians(30.0))
    data = {
        "name": "geometry_stress", "dimension": 2,
        "resolution": {"dp": dp, "h_over_dp": 2.0},
        "domain": {"min": [-0.1, -0.1], "max": [2.2, 1.0]},
        "geometry": {
            "fluid": [{"type": "box", "name": "column", "min": [0.0, 0.1], "max": [0.4, 0.44]}],
            "solids": [
                {"type": "tank", "name": "tank", "min": [0.0, 0.0], "max": [1.6, 0.45]},
                {"type": "polygon", "name": "notched bed", "vertices": bed},
                {"type": "box", "name": "plate", "min": [0.9, 0.1], "max": [0.9 + plate, 0.25]},
                {"type": "polygon", "name": "slope",
                 "vertices": [[1.2, 0.1], [1.6, 0.1], [1.6, slope_top]]}]},
        "physics": {"boundary": boundary},
        "time": {"end": end, "output_interval": 0.01, "probe_interval": end},
        "output": {"vtk": False},
    }
    return case_from_dict(data)
