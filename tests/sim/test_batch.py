"""The batch kernel of many runs (runtime/sim/batch.py, generated closed_loop_batch) against the
single-run kernel, run by run, and its figures of merit against the figures computed here from the
single run's trajectory (tests/sim/metrics_reference.py, numpy, not the generated metrics C); the
controllers' reset against a zeroed state."""
import copy
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from fopid.generated import controller as gc
from fopid.generated._clib import MAX_BATCH_RUNS
from fopid.generated.metrics import METRICS
from fopid.runtime.sim.batch import KEEP_BYTES, controllers_per_call, groups, run_batch
from fopid.runtime.sim.config import parse_experiment
from fopid.runtime.sim.controllers import Controllers
from fopid.runtime.sim.kernel import run_kernel
from fopid.runtime.sim.metrics import run_metrics
from fopid.runtime.sim.spec import Specification, check, meets_each

from metrics_reference import assert_figures_match, reference_figures

ROOT = Path(__file__).resolve().parents[2]
BASE = tomllib.loads((ROOT / "configs" / "rojas_fopd.toml").read_text())


def config(**sections) -> dict:
    data = copy.deepcopy(BASE)
    data["experiment"]["duration"] = 0.4
    for sec, vals in sections.items():
        data.setdefault(sec, {}).update(vals)
    return data


def experiment(**sections):
    return parse_experiment(config(**sections), "batch", ROOT / "configs")


def assert_batch_figures_from_trajectory(res, i, ex):
    """Run i's figures of the batch against those computed here from the single kernel's trajectory."""
    run = run_kernel(ex)
    for j, got in enumerate(res.run_metrics(i)["joints"]):
        want = reference_figures(run.t, run.q[:, j], ex.r[j], ex.q0[j], run.u[:, j], run.ua[:, j])
        assert_figures_match(got, want, where=f"run {i} joint {j + 1}")


def test_every_run_of_a_batch_equals_its_own_kernel_run_and_metrics():
    # parameters, I/O gains (K_A), noise seeds, initial states and references vary within one call;
    # one run leaves its joint range (stopped by the joint limit) between two complete ones
    lim = [[-1.0, 1.0], [-3.0, 3.0], [-3.0, 3.0]]
    exs = [experiment(plant={"m3": 0.2 + 0.05 * i, "K_A": 7.5 + 0.4 * i},
                      io={"noise_std_rad": 1e-4, "seed": i + 1, "joint_limits_rad": lim},
                      reference={"q0": [0.01 * i, 0.0, -0.01 * i], "r": [0.5, 0.3 + 0.1 * i, 0.5]})
           for i in range(4)]
    exs.insert(2, experiment(reference={"r": [2.0, 0.5, 0.5]}, io={"joint_limits_rad": lim}))
    res = run_batch(exs)
    assert len(groups(exs)) == 1  # one call: these share the controllers, limits, timing and I/O layout
    for i, ex in enumerate(exs):
        assert res.run_metrics(i) == run_metrics(run_kernel(ex)), i
        assert_batch_figures_from_trajectory(res, i, ex)
    assert res.stopped[2] is not None and "joint 1" in res.stopped[2]
    assert all(res.stopped[i] is None for i in (0, 1, 3, 4))
    assert int(res.status[2, 0]) < exs[2].samples + 1 == int(res.status[0, 0])


def test_the_batch_reports_the_seconds_of_its_c_calls():
    import time

    ex = experiment()
    t0 = time.perf_counter()
    one = run_batch([ex])
    wall_one = time.perf_counter() - t0
    assert 0 < one.kernel_s <= wall_one  # part of the call's own time (no speed is asserted)
    two = run_batch([ex, experiment(experiment={"period": 2e-3})])  # two groups: two calls, both counted
    assert len(groups(two.experiments)) == 2 and two.kernel_s > 0


@pytest.mark.parametrize("operator", [{"method": "gl-short", "memory": 200}, {"method": "gl"},
                                      {"method": "oustaloup", "order": 4}])
def test_a_reused_controller_state_runs_as_a_fresh_one(operator):
    # the same experiment twice in one call, after a run with other gains and a longer operator (more
    # sections, a longer memory): the reset between runs must leave nothing of the run before in the
    # operator's state (GL ring, SOS sections)
    longer = {**operator, **({"memory": 400} if "memory" in operator else {"order": 8})}
    other = experiment(controller={"mode": "feedback", "Kp": [60.0, 30.0, 90.0], "operator": longer})
    ex = experiment(controller={"mode": "feedback", "operator": operator})
    ref = run_metrics(run_kernel(ex))
    res = run_batch([other, ex, ex])
    assert len(groups([other, ex, ex])) == 1
    assert res.run_metrics(1) == ref and res.run_metrics(2) == ref


@pytest.mark.parametrize("operator", [{"method": "gl-short", "memory": 50}, {"method": "gl"},
                                      {"method": "maione", "order": 5}])
def test_controller_reset_gives_the_outputs_of_a_zeroed_state(operator):
    ex = experiment(controller={"mode": "feedback", "family": "PIlDa", "Ti": 0.5, "lam": 0.4,
                                "operator": operator})
    ctrl = Controllers(list(ex.joints), ex.period)
    rng = np.random.default_rng(3)
    ys = rng.normal(0.0, 0.2, (300, ex.n_joints))

    def outputs(state):
        u, out = np.zeros(ex.n_joints), []
        for k, y in enumerate(ys):
            gc.step_n(ctrl.cfg, state, k * ex.period, np.array(ex.r), y, u)
            out.append(u.copy())
        return np.array(out)

    fresh = outputs(np.zeros(ctrl.state.size))
    dirty = np.full(ctrl.state.size, 7.0)
    gc.reset_n(ctrl.cfg, dirty)
    assert np.array_equal(outputs(dirty), fresh)
    # the state that reset clears matters: without it the outputs differ
    assert not np.array_equal(outputs(np.full(ctrl.state.size, 7.0)), fresh)


def test_groups_split_at_what_one_call_shares_and_at_the_run_and_controller_limits():
    a = experiment()
    b = experiment(controller={"Kp": [41.0, 52.0, 70.0]})  # other controllers: the same call
    c = experiment(experiment={"period": 2e-3})             # another period: another call
    assert groups([a, a, b, b, a]) == [(0, 5)]
    assert groups([a, b, c, c, a]) == [(0, 2), (2, 4), (4, 5)]
    n = MAX_BATCH_RUNS + 3
    assert groups([a] * n) == [(0, MAX_BATCH_RUNS), (MAX_BATCH_RUNS, n)]
    k = controllers_per_call(3)
    assert k * 3 * gc.CONFIG_SIZE * 8 <= KEEP_BYTES < (k + 1) * 3 * gc.CONFIG_SIZE * 8
    many = [experiment(controller={"Kp": [10.0 + i, 52.0, 70.0]}) for i in range(k + 2)]
    # a controller seen before in the call does not count again
    assert groups(many[:k] + [many[0]] + many[k:]) == [(0, k + 1), (k + 1, k + 3)]
    with pytest.raises(ValueError, match="no experiments"):
        run_batch([])


def test_the_kernel_refuses_a_batch_past_its_run_limit():
    ex = experiment()
    fn = ex.model._ext().closed_loop_batch
    with pytest.raises(ValueError, match="n_runs"):
        fn(*([np.zeros(1)] * 10), MAX_BATCH_RUNS + 1, 1, 1, 1, 0.001, 1, 1, *([np.zeros(1)] * 5))


def _kernel_args(exs):
    """The batch kernel's arguments for two runs of ``exs``' shared setup, as run_batch builds them, with the
    controller numbers left to the caller (the last but 14th argument: ctrl_of_run)."""
    from fopid.generated.loop import ROW_GROUPS, STATUS_SIZE
    from fopid.runtime.sim.controllers import configuration
    from fopid.runtime.sim.friction import loop_parameters
    from fopid.runtime.sim.loop import make_io
    from fopid.runtime.sim.reference import reference_config

    ex, m = exs[0], exs[0].model
    ios = [make_io(e) for e in exs]
    p = np.concatenate([loop_parameters(e, m.parameters(**e.params)) for e in exs])
    cfg = np.concatenate([configuration(tuple(e.joints), ex.period) for e in exs])
    x0 = np.concatenate([np.r_[e.q0, e.qd0] for e in exs])
    return dict(p=p, cfg=cfg, io_cfg=np.concatenate([io.cfg for io in ios]),
                io0=np.concatenate([io.initial_state() for io in ios]), x0=x0,
                r=np.concatenate([reference_config(e.reference, e.q0, e.r) for e in exs]),
                lo=np.array([a for a, _ in ex.joint_limits]), hi=np.array([b for _, b in ex.joint_limits]),
                t=np.arange(ex.samples + 1) * ex.period, io_len=int(ios[0].cfg.size),
                ref_len=int(reference_config(ex.reference, ex.q0, ex.r).size), ex=ex,
                state=np.zeros(3 * gc.STATE_SIZE), io_state=np.zeros(ios[0].initial_state().size),
                traj=np.empty((ex.samples + 1) * len(ROW_GROUPS) * 3), status=np.zeros(len(exs) * STATUS_SIZE),
                metrics=np.zeros(len(exs) * 3 * len(METRICS)))


@pytest.mark.parametrize("numbers", [[0.0, 2.0], [0.0, -1.0], [0.5, 1.0], [0.0, math.nan]])
def test_the_kernel_refuses_a_controller_number_out_of_range_or_not_an_integer(numbers):
    exs = [experiment(), experiment(controller={"Kp": [41.0, 52.0, 70.0]})]
    a = _kernel_args(exs)
    fn = a["ex"].model._ext().closed_loop_batch
    with pytest.raises(ValueError):
        fn(a["p"], a["cfg"], np.array(numbers), a["io_cfg"], a["io0"], a["x0"], a["r"], a["lo"], a["hi"], a["t"], 2, 2,
           a["io_len"], a["ref_len"], a["ex"].period, a["ex"].substeps, a["ex"].samples, a["state"], a["io_state"], a["traj"],
           a["status"], a["metrics"])
    assert not a["status"].any()  # refused before any run


def test_runs_of_different_controllers_in_one_call_equal_their_own_kernel_runs():
    # gains, FO orders (alpha, lambda), operators of other lengths (a 200-sample GL memory, an Oustaloup
    # filter of 9 sections, Maione's of 3) and families in one call, in an order that returns to the first
    fo = {"family": "PIlDa", "mode": "feedback", "Kp": 30.0, "Ti": 1.0, "Td": 0.05, "lam": 0.7}
    exs = [experiment(controller={"Kp": [41.0, 52.0, 70.0]}),
           experiment(controller={**fo, "alpha": 0.5, "operator": {"method": "gl-short", "memory": 200}}),
           experiment(controller={**fo, "alpha": 0.3, "operator": {"method": "oustaloup", "order": 4}}),
           experiment(controller={"Kp": [41.0, 52.0, 70.0]}),
           experiment(controller={"family": "PID", "Kp": 30.0, "Ti": 2.0, "Td": 0.02}, plant={"m3": 0.4}),
           experiment(controller={**fo, "alpha": 0.8, "operator": {"method": "maione", "order": 3}})]
    assert groups(exs) == [(0, len(exs))]
    res = run_batch(exs)
    for i, ex in enumerate(exs):
        assert res.run_metrics(i) == run_metrics(run_kernel(ex)), i
        assert_batch_figures_from_trajectory(res, i, ex)


@pytest.mark.parametrize("spec", [Specification(), Specification(overshoot_pct=None, settling_time_s=0.3,
                                                                   steady_state_error_rad=None, peak_voltage_v=9.0),
                                  Specification(overshoot_pct=None, settling_time_s=None, steady_state_error_rad=None)])
def test_meets_each_is_check_on_every_joint(spec):
    rng = np.random.default_rng(5)
    figs = {"overshoot_pct": rng.uniform(0, 4, 200), "settling_time_s": rng.uniform(0, 2, 200),
            "steady_state_error_rad": rng.uniform(-2e-3, 2e-3, 200), "peak_command_v": rng.uniform(5, 12, 200),
            "peak_rate_v_per_s": rng.uniform(0, 1e4, 200)}
    for k in figs:
        figs[k][rng.integers(0, 200, 20)] = math.nan  # missing figures do not meet their clause
    got = meets_each(spec, figs)
    want = [check(spec, {k: None if math.isnan(v[i]) else float(v[i]) for k, v in figs.items()})["meets_specification"]
            for i in range(200)]
    assert got.tolist() == want
    assert got.any() and (not got.all() or not spec.clauses())
