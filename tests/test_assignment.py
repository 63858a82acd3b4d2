import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.assignment import Assigner, closest_robot, distance_matrix


def pts(prefix, arr):
    return {f"{prefix}{i}": np.asarray(p, float) for i, p in enumerate(arr)}


def test_closest_robot_can_give_one_robot_two_targets():
    robots = {"r0": np.array([0.0, 0.0]), "r1": np.array([10.0, 0.0])}
    targets = {"t0": np.array([1.0, 0.0]), "t1": np.array([0.0, 1.5])}
    assert closest_robot(robots, targets) == {"t0": "r0", "t1": "r0"}
    out = Assigner().assign(robots, targets)
    assert out == {"r0": "t0", "r1": "t1"} or out == {"r0": "t1", "r1": "t0"}
    assert len(set(out.values())) == len(out)


def test_closest_robot_eq13_distance_and_edge_cases():
    robots, targets, d = distance_matrix({"b": [3.0, 4.0], "a": [0.0, 0.0]}, {"t": [0.0, 0.0]})
    assert robots == ["a", "b"] and targets == ["t"]
    np.testing.assert_allclose(d, [[0.0], [5.0]])
    assert closest_robot({}, {"t": [0.0, 0.0]}) == {}
    assert closest_robot({"r": [np.nan, 0.0], "s": [9.0, 9.0]}, {"t": [0.0, 0.0]}) == {"t": "s"}
    assert Assigner().assign({}, {"t": [0, 0]}) == {} and Assigner().assign({"r": [0, 0]}, {}) == {}


def brute_force(d, gate=np.inf):
    """(-number of feasible pairs, total distance), minimised over all injective maps (smaller side -> larger)."""
    if d.shape[0] > d.shape[1]:
        return brute_force(d.T, gate)
    keys = []
    for perm in itertools.permutations(range(d.shape[1]), d.shape[0]):
        pairs = [(i, j) for i, j in enumerate(perm) if d[i, j] <= gate]
        keys.append((-len(pairs), sum(d[i, j] for i, j in pairs)))
    return min(keys)


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), k=st.integers(1, 5), m=st.integers(1, 5), gated=st.booleans())
def test_hungarian_is_one_to_one_and_optimal_vs_brute_force(seed, k, m, gated):
    rng = np.random.default_rng(seed)
    robots, targets = pts("r", rng.uniform(0, 10, (k, 2))), pts("t", rng.uniform(0, 10, (m, 2)))
    gate = 5.0 if gated else np.inf
    a = Assigner(gate_m=gate)
    out = a.assign(robots, targets)
    assert len(set(out.values())) == len(out) <= min(k, m)  # each robot <= 1 target and each target <= 1 robot
    r_ids, t_ids, d = distance_matrix(robots, targets)
    total = sum(d[r_ids.index(r), t_ids.index(t)] for r, t in out.items())
    assert all(d[r_ids.index(r), t_ids.index(t)] <= gate for r, t in out.items())
    n_best, cost_best = brute_force(d, gate)
    assert len(out) == -n_best
    assert total == pytest.approx(cost_best, abs=1e-9)
    assert a.last_cost == pytest.approx(total)


def test_gating_drops_far_pairs():
    robots = {"r0": np.array([0.0, 0.0]), "r1": np.array([100.0, 0.0])}
    targets = {"t0": np.array([1.0, 0.0]), "t1": np.array([0.0, 2.0])}
    out = Assigner(gate_m=5.0).assign(robots, targets)
    assert out == {"r0": "t0"}  # r1 is 100 m away from both: no target rather than a far one
    assert Assigner(gate_m=0.5).assign(robots, targets) == {}
    assert len(Assigner().assign(robots, targets)) == 2


def test_switch_penalty_keeps_previous_within_penalty_and_switches_when_clearly_better():
    targets = {"t": np.array([0.0, 0.0])}
    previous = {"r0": "t"}
    a = Assigner(switch_penalty_m=1.0)
    # r1 is 0.5 m closer than r0: within the penalty -> keep r0
    near = {"r0": np.array([3.0, 0.0]), "r1": np.array([2.5, 0.0])}
    assert a.assign(near, targets, previous) == {"r0": "t"}
    assert a.assign(near, targets, None) == {"r1": "t"}  # no previous: plain nearest
    # r1 is 2 m closer: clearly better -> switch
    far = {"r0": np.array([3.0, 0.0]), "r1": np.array([1.0, 0.0])}
    assert a.assign(far, targets, previous) == {"r1": "t"}


def test_switch_penalty_avoids_flipping_a_swap():
    robots = {"r0": np.array([0.0, 0.0]), "r1": np.array([0.0, 1.0])}
    prev = {"r0": "ta", "r1": "tb"}
    # the swapped assignment is 0.2 m shorter in total
    targets = {"ta": np.array([5.0, 0.6]), "tb": np.array([5.0, 0.4])}
    r, t, d = distance_matrix(robots, targets)
    gain = (d[0, 0] + d[1, 1]) - (d[0, 1] + d[1, 0])
    assert 0 < gain < 1.0
    assert Assigner(switch_penalty_m=0.5).assign(robots, targets, prev) == prev
    assert Assigner(switch_penalty_m=0.0).assign(robots, targets, prev) == {"r0": "tb", "r1": "ta"}


def test_assigner_rejects_bad_parameters():
    with pytest.raises(ValueError):
        Assigner(gate_m=0.0)
    with pytest.raises(ValueError):
        Assigner(switch_penalty_m=-1.0)
