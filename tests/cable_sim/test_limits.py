"""The run's limits (cable_sim.limits) and the thrust range the plant applies."""
import numpy as np

from cable_sim.limits import LimitMonitor, RunLimits
from cable_sim.plant import Plant
from tests.cable_sim.test_integrators import paper_params


def _out(x, T):
    return {"quad_positions": np.asarray(x, dtype=float), "tensions": np.asarray(T, dtype=float)}


FAR = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]


def test_each_limit_ends_with_its_kind_and_none_before():
    L = RunLimits(collision_distance=0.3, max_tension=50.0, saturation_time=0.01, thrust_range=(0.0, 40.0))
    mon = LimitMonitor(L, 3, 0.0025)
    assert mon.check(_out(FAR, [10, 10, 10]), np.array([10.0, 10.0, 10.0])) is None
    hit = mon.check(_out([[0, 0, 0], [0.29, 0, 0], [0, 1, 0]], [1, 1, 1]), np.zeros(3))
    assert hit.kind == "collision" and "quad1 and quad2" in hit.detail
    assert LimitMonitor(L, 3, 0.0025).check(_out([[0, 0, 0], [0.31, 0, 0], [0, 1, 0]], [1, 1, 1]),
                                            np.zeros(3)) is None
    hit = LimitMonitor(L, 3, 0.0025).check(_out(FAR, [10, 50.5, 10]), np.zeros(3))
    assert hit.kind == "max_tension" and "cable 2" in hit.detail
    # a thrust outside the range: ends only after saturation_time, and the count restarts inside it
    mon = LimitMonitor(L, 3, 0.0025)
    f = np.array([10.0, 10.0, -1.0])
    assert [mon.check(_out(FAR, [1, 1, 1]), f) for _ in range(4)] == [None] * 4     # 4 x 2.5 ms = 10 ms
    assert mon.check(_out(FAR, [1, 1, 1]), np.array([10.0, 10.0, 5.0])) is None      # back in range
    assert [mon.check(_out(FAR, [1, 1, 1]), f) for _ in range(4)] == [None] * 4
    hit = mon.check(_out(FAR, [1, 1, 1]), f)
    assert hit.kind == "saturation" and "quad3" in hit.detail


def test_the_payload_farther_than_the_bound_from_its_reference_ends_the_run():
    from sanm_common.reference import Reference
    ref = Reference.from_dict({"type": "paper_circle", "paper_circle": {"centre": [-4.0, 0.0], "radius": 4.0,
                                                                        "period": 10.0, "height": 1.0, "phase": 0.0}})
    L = RunLimits(max_position_error=3.0)
    mon = LimitMonitor(L, 3, 0.0025, ref)
    x = ref.evaluate(2.0)["x"]
    assert mon.check(_out(FAR, [1, 1, 1]), np.ones(3), 2.0, x + [0.0, 2.99, 0.0]) is None
    hit = mon.check(_out(FAR, [1, 1, 1]), np.ones(3), 2.0, x + [0.0, 0.0, -3.01])
    assert hit.kind == "diverged" and "3.01 m" in hit.detail and "plant.max_position_error 3 m" in hit.detail
    hit = mon.check(_out(FAR, [1, 1, 1]), np.ones(3), 2.0, x + np.nan)      # a lost state is no pass
    assert hit.kind == "diverged"
    # without a reference (a plant on its own) or a position, no bound
    assert LimitMonitor(L, 3, 0.0025).check(_out(FAR, [1, 1, 1]), np.ones(3), 2.0, x + 100.0) is None
    assert mon.check(_out(FAR, [1, 1, 1]), np.ones(3)) is None


def test_the_plant_applies_the_thrust_clipped_to_its_range():
    p = paper_params()
    s0 = Plant(p).state
    runs = {}
    for name, f in (("below", [7.0, -5.0, 7.0]), ("at_min", [7.0, 0.0, 7.0]), ("above", [7.0, 7.0, 250.0]),
                    ("at_max", [7.0, 7.0, 100.0]), ("inside", [7.0, 7.0, 7.0])):
        plant = Plant(p, s0)
        plant.step(0.0, np.array(f), np.zeros((3, 3)), period=0.01)
        runs[name] = plant.state_vector
    np.testing.assert_array_equal(runs["below"], runs["at_min"])
    np.testing.assert_array_equal(runs["above"], runs["at_max"])
    assert not np.array_equal(runs["inside"], runs["at_min"])


def test_the_compiled_check_answers_as_the_readable_one():
    """check() (the compiled common case, period_kernel.within_limits, then readable_check
    for the detail) and readable_check alone agree on random periods near every limit:
    the same hits, and the same saturation clocks after each period."""
    from sanm_common.reference import Reference
    ref = Reference.from_dict({"type": "paper_circle", "paper_circle": {"centre": [-4.0, 0.0], "radius": 4.0,
                                                                        "period": 10.0, "height": 1.0, "phase": 0.0}})
    L = RunLimits(collision_distance=0.3, max_tension=50.0, saturation_time=0.02, thrust_range=(0.0, 40.0),
                  max_position_error=3.0)
    rng = np.random.default_rng(7)
    for reference in (ref, None):
        fast, slow = LimitMonitor(L, 3, 0.0025, reference), LimitMonitor(L, 3, 0.0025, reference)
        assert fast._compiled is not None
        slow._compiled = None                      # readable_check only
        kinds = set()
        for k in range(400):
            t = k * 0.0025
            x = 0.45 * np.array(FAR, dtype=float) + rng.normal(0.0, 0.06, (3, 3))
            T = rng.uniform(0.0, 50.4, 3)
            f = rng.uniform(-2.0, 42.0, 3)
            if k % 50 >= 30:
                f[2] = -1.0                        # out of range long enough to saturate
            x0 = ref.evaluate(t)["x"] + rng.normal(0.0, 1.6, 3)
            a, b = fast.check(_out(x, T), f, t, x0), slow.check(_out(x, T), f, t, x0)
            assert a == b, (k, a, b)
            np.testing.assert_array_equal(fast._out_of_range, slow._out_of_range)
            kinds.add(None if a is None else a.kind)
        assert kinds >= {None, "collision", "max_tension", "saturation"} and ("diverged" in kinds) == (reference is not None)
