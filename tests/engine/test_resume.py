"""Checkpoint and resume: N steps in one go equal N/2 + resume + N/2, bitwise on the CPU."""

import h5py
import numpy as np

from engine.run import Callbacks, Simulation
from tests.engine.cases import preset, tamper_at, tank_2d


def _last_frame(path):
    with h5py.File(path / "result.h5") as f:
        g = f["frames"][sorted(f["frames"])[-1]]
        order = np.argsort(g["id"][...])
        state = {k: g[k][...][order] for k in ("position", "velocity", "density")}
        probes = {k: (f[f"probes/{k}/time"][...], f[f"probes/{k}/value"][...])
                  for k in f["probes"]}
        return g.attrs["step"], g.attrs["time"], state, probes


def test_resume_reproduces_an_uninterrupted_run_bitwise(tmp_path):
    # Probes every 10 ms (about 70 steps): the checkpoint at step 120 falls inside an interval,
    # so the back-wall sensor's time average must carry its integral across the resume.
    case = preset("dam_break_2d", resolution={"dp": 0.05715 / 15},
                  time={"probe_interval": 0.01})
    whole, half = tmp_path / "whole", tmp_path / "half"
    n = 240
    Simulation(case, whole).run(max_steps=n)
    Simulation(case, half).run(max_steps=n // 2)
    resumed = Simulation.resume(half).run(max_steps=n // 2)
    assert resumed.resumed_from_step == n // 2
    step_a, t_a, state_a, probes_a = _last_frame(whole)
    step_b, t_b, state_b, probes_b = _last_frame(half)
    assert step_a == step_b == n
    assert t_a == t_b
    for k in state_a:
        assert np.array_equal(state_a[k], state_b[k]), k
    for k in probes_a:
        assert np.array_equal(probes_a[k][0], probes_b[k][0])
        assert np.array_equal(probes_a[k][1], probes_b[k][1], equal_nan=True)


def _one_out(b):
    b.pos[0, b.nb] = -10.0          # one fluid particle far left of the domain


def test_a_particle_excluded_before_the_checkpoint_stays_excluded_after_it(tmp_path):
    # The checkpoint holds excluded particles past the active ones; the resumed run must sort
    # only the active ones (sorting all of them brought the excluded one back and cut an
    # active one off), so the two runs end with the same particles in the same state.
    case = tank_2d(dp=0.02, depth=0.3, end=1.0)
    whole, half = tmp_path / "whole", tmp_path / "half"
    n = 60
    for folder, steps in ((whole, n), (half, n // 2)):
        box, hook = tamper_at(10, _one_out)
        box["sim"] = Simulation(case, folder, callbacks=Callbacks(should_stop=hook))
        report = box["sim"].run(max_steps=steps)
        assert report.n_excluded == 1
    resumed = Simulation.resume(half).run(max_steps=n // 2)
    assert resumed.n_excluded == 1
    step_a, _, state_a, _ = _last_frame(whole)
    step_b, _, state_b, _ = _last_frame(half)
    assert step_a == step_b == n
    for k in state_a:
        assert np.array_equal(state_a[k], state_b[k]), k
