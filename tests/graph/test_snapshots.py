"""3D-Mem's snapshot memory: selection rules by hand, invariants, updates, the selector protocol."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from obsgraph.core import ConfigError, FormatError, config_from_dict
from obsgraph.graph.snapshots import Snapshot, SnapshotConfig, SnapshotMemory
from obsgraph.graph.views import ViewSelector, ViewSelectorState


def _check_invariants(memory: SnapshotMemory, m: np.ndarray, min_detections: int = 1) -> None:
    eligible = set(np.flatnonzero(m.sum(axis=0) >= min_detections).tolist())
    members = [obj for snapshot in memory.snapshots for obj in snapshot.cluster]
    assert len(members) == len(set(members)), "every object is in at most one snapshot"
    assert set(members) == eligible, "every eligible object is in a snapshot"
    for snapshot in memory.snapshots:
        assert snapshot.cluster and all(m[snapshot.frame, obj] for obj in snapshot.cluster), "detected in its frame"


def test_a_cluster_no_frame_sees_whole_is_split_by_two_means() -> None:
    # o0 (0, 0) and o1 (0.5, 0) are close, o2 (10, 0) far. No frame detected all three, so the
    # root {o0, o1, o2} is split by 2-means into {o0, o1} and {o2}. The larger half goes first:
    # f0 is the only frame with both -> snapshot f0 = {o0, o1}. Then {o2}: frames f1 (2 objects)
    # and f2 (1 object); f1 ranks first and none is chosen yet -> snapshot f1 = {o2}.
    m = np.array([[1, 1, 0], [0, 1, 1], [0, 0, 1]], dtype=bool)
    centers = np.array([[0.0, 0.0], [0.5, 0.0], [10.0, 0.0]])
    memory = SnapshotMemory()
    delta = memory.update(m, object_centers_xy=centers, agent_xy=[0.0, 0.0])
    assert memory.snapshots == (Snapshot(0, frozenset({0, 1})), Snapshot(1, frozenset({2})))
    assert delta.targets == {0, 1, 2} and delta.added_frames == (0, 1) and delta.dissolved_frames == ()
    _check_invariants(memory, m)


def test_confidence_order_and_preference_for_frames_chosen_this_round() -> None:
    # Objects o0, o1, o4 near (0, 0); o2, o3 near (10, 0). f0 and f1 both detect {o0, o1, o2, o4}
    # (confidences differ), f2 detects only o3. The root is split into {o0, o1, o4} and {o2, o3}.
    # {o0, o1, o4}: f0 and f1 tie on size (4); confidence sums 2.7 vs 1.5 -> f0.
    # {o2, o3}: no frame has both -> split 1/1 -> {o2}, then {o3}.
    # {o2}: f0 and f1 tie on size; o2's confidence ranks f1 first (0.8 > 0.3), but f0 was already
    # chosen this round -> f0 (its snapshot becomes {o0, o1, o2, o4}). {o3} -> f2.
    m = np.array([[1, 1, 1, 0, 1], [1, 1, 1, 0, 1], [0, 0, 0, 1, 0]], dtype=bool)
    confidences = np.array([[0.9, 0.9, 0.3, 0.0, 0.9], [0.5, 0.5, 0.8, 0.0, 0.5], [0.0, 0.0, 0.0, 0.7, 0.0]])
    centers = np.array([[0.0, 0.0], [0.3, 0.0], [10.0, 0.0], [10.3, 0.0], [0.15, 0.3]])
    memory = SnapshotMemory()
    memory.update(m, object_centers_xy=centers, agent_xy=[0.0, 0.0], confidences=sp.csr_matrix(confidences))
    assert memory.snapshots == (Snapshot(0, frozenset({0, 1, 2, 4})), Snapshot(2, frozenset({3})))
    _check_invariants(memory, m)
    # Without confidences every detection counts 1: f0 and f1 tie completely, the lower index wins.
    plain = SnapshotMemory()
    plain.update(m, object_centers_xy=centers, agent_xy=[0.0, 0.0])
    assert plain.snapshots == memory.snapshots


def test_untouched_snapshots_are_kept_and_touched_ones_re_clustered() -> None:
    # Step 1: group A = {o0, o1, o2} near (0, 0) seen by f0, group B = {o3, o4} near (20, 0) by f1.
    centers = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [20.0, 0.0], [21.0, 0.0], [0.5, 0.5]])
    m1 = np.array([[1, 1, 1, 0, 0], [0, 0, 0, 1, 1]], dtype=bool)
    memory = SnapshotMemory()
    memory.update(m1, object_centers_xy=centers[:5], agent_xy=[0.0, 0.0])
    assert memory.snapshots == (Snapshot(0, frozenset({0, 1, 2})), Snapshot(1, frozenset({3, 4})))
    # Step 2: f2 sees A again and a new o5. Targets: o5 and everything within 4 m of the agent
    # (A), so f0 is dissolved; B is 20 m away and untouched. f2 (4 objects) holds all targets.
    m2 = np.zeros((3, 6), dtype=bool)
    m2[:2, :5] = m1
    m2[2, [0, 1, 2, 5]] = True
    delta = memory.update(m2, object_centers_xy=centers, agent_xy=[0.0, 0.0])
    assert memory.snapshots == (Snapshot(1, frozenset({3, 4})), Snapshot(2, frozenset({0, 1, 2, 5})))
    assert delta.targets == {0, 1, 2, 5} and delta.dissolved_frames == (0,)
    assert delta.added_frames == (2,) and delta.removed_frames == (0,)
    _check_invariants(memory, m2)
    # Step 3: the agent is far from everything, but the object layer re-associated o4 away from
    # f1 (only the new f3 sees it): f1's snapshot is invalid and dissolved, f2's is untouched.
    # {o3, o4} has no common frame any more -> split 1/1: {o3} -> f1, {o4} -> f3.
    m3 = np.zeros((4, 6), dtype=bool)
    m3[:3] = m2
    m3[1, 4] = False
    m3[3, 4] = True
    delta = memory.update(m3, object_centers_xy=centers, agent_xy=[50.0, 50.0])
    assert delta.dissolved_frames == (1,) and delta.targets == {3, 4}
    assert memory.snapshots == (
        Snapshot(1, frozenset({3})),
        Snapshot(2, frozenset({0, 1, 2, 5})),
        Snapshot(3, frozenset({4})),
    )
    _check_invariants(memory, m3)


def _walk(seed: int, n_objects: int = 40, n_frames: int = 16) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Frames along a walk seeing the objects within 3 m; columns ordered by first sighting."""
    rng = np.random.default_rng(seed)
    objects_xy = rng.uniform(0, 12, (n_objects, 2))
    poses = np.cumsum(rng.normal(0, 1.0, (n_frames, 2)), axis=0) + 6
    near = np.linalg.norm(poses[:, None] - objects_xy[None], axis=2) < 3.0
    order = list(dict.fromkeys(obj for row in near for obj in np.flatnonzero(row).tolist()))
    m = near[:, order]
    return m, objects_xy[order], poses, rng.uniform(0.3, 1.0, m.shape) * m


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_invariants_hold_over_a_walk(seed: int) -> None:
    m, centers, poses, confidences = _walk(seed)
    memory = SnapshotMemory(SnapshotConfig(min_detections=2))
    for n in range(2, m.shape[0] + 1, 2):
        seen = np.flatnonzero(m[:n].any(axis=0))
        k = seen.max() + 1 if seen.size else 0
        selection = memory.select_views(
            m[:n, :k], confidences=confidences[:n, :k], object_centers_xy=centers[:k], agent_xy=poses[n - 1]
        )
        _check_invariants(memory, m[:n, :k], min_detections=2)
        assert selection.view_indices == tuple(s.frame for s in memory.snapshots)
        for entry, snapshot in zip(selection.views, memory.snapshots, strict=True):
            assert entry.represented_objects == snapshot.cluster and entry.cluster is None
            assert entry.seen_objects == set(np.flatnonzero(m[entry.view, :k]).tolist())


@settings(max_examples=30, deadline=None)
@given(
    arrays(np.bool_, st.tuples(st.integers(1, 5), st.integers(1, 6))),
    arrays(np.float64, 12, elements=st.floats(-5, 5)),
    st.integers(0, 2),
)
def test_invariants_on_random_detections(m: np.ndarray, coordinates: np.ndarray, agent_object: int) -> None:
    n_objects = m.shape[1]
    centers = coordinates[: 2 * n_objects].reshape(n_objects, 2)
    memory = SnapshotMemory()
    memory.update(m[:, : n_objects // 2], object_centers_xy=centers[: n_objects // 2], agent_xy=centers[0])
    memory.update(m, object_centers_xy=centers, agent_xy=centers[min(agent_object, n_objects - 1)])
    _check_invariants(memory, m)


def test_snapshot_memory_is_a_view_selector_and_checks_its_inputs() -> None:
    memory = SnapshotMemory()
    assert isinstance(memory, ViewSelector)
    m = np.array([[1, 1, 0], [0, 1, 1]], dtype=bool)
    centers = np.zeros((3, 2))
    with pytest.raises(FormatError):
        memory.select_views(m)
    with pytest.raises(FormatError):
        memory.update(m, object_centers_xy=np.zeros((2, 2)), agent_xy=[0.0, 0.0])
    with pytest.raises(FormatError):
        memory.update(m, object_centers_xy=centers, agent_xy=[0.0])
    with pytest.raises(FormatError):
        memory.update(m, object_centers_xy=centers, agent_xy=[0.0, 0.0], confidences=np.ones((2, 2)))
    with pytest.raises(FormatError):
        memory.update(m, object_centers_xy=centers, agent_xy=[0.0, 0.0], confidences=-np.ones((2, 3)))
    selection = memory.select_views(m, object_centers_xy=centers, agent_xy=[0.0, 0.0])
    assert selection.uncovered_objects == frozenset() and selection.n_views == 2 and selection.n_objects == 3
    with pytest.raises(FormatError):
        memory.update(m[:, :2], object_centers_xy=centers[:2], agent_xy=[0.0, 0.0])
    for bad in ({"target_radius_m": -1.0}, {"min_detections": 0}, {"kmeans_n_init": 0}, {"radius": 4.0}):
        with pytest.raises(ConfigError):
            config_from_dict(SnapshotConfig, bad)


def test_identical_centres_are_halved_in_index_order() -> None:
    # Three objects at one point, no frame sees them all: 2-means cannot split them, so the
    # cluster is halved in index order ({o0} | {o1, o2}); {o1, o2} fits f1.
    m = np.array([[1, 0, 0], [0, 1, 1], [1, 1, 0]], dtype=bool)
    memory = SnapshotMemory()
    memory.update(m, object_centers_xy=np.ones((3, 2)), agent_xy=[1.0, 1.0])
    assert memory.snapshots == (Snapshot(1, frozenset({1, 2})), Snapshot(2, frozenset({0})))


def test_state_round_trip_is_exact_and_malformed_states_are_format_errors() -> None:
    m, centers, poses, confidences = _walk(4)
    memory = SnapshotMemory(SnapshotConfig(target_radius_m=3.0))
    memory.update(m[:8], object_centers_xy=centers, agent_xy=poses[7], confidences=confidences[:8])
    state = memory.to_state()
    restored = SnapshotMemory.from_state(
        ViewSelectorState({k: np.array(v) for k, v in state.arrays.items()}, dict(state.document))
    )
    assert restored.config == memory.config and restored.snapshots == memory.snapshots
    assert restored.update(m, object_centers_xy=centers, agent_xy=poses[-1]) == memory.update(
        m, object_centers_xy=centers, agent_xy=poses[-1]
    )
    assert restored.selection == memory.selection
    owners = np.array(state.arrays["snapshot_of_object"])
    undetected = owners.copy()
    undetected[0] = int(np.flatnonzero(~m[:8, 0])[0])
    for bad in (
        ViewSelectorState(state.arrays, {**state.document, "format": "obsgraph-view-layer"}),
        ViewSelectorState({**state.arrays, "snapshot_of_object": owners[:-1]}, state.document),
        ViewSelectorState({**state.arrays, "snapshot_of_object": undetected}, state.document),
        ViewSelectorState({k: v for k, v in state.arrays.items() if k != "snapshot_of_object"}, state.document),
    ):
        with pytest.raises(FormatError):
            SnapshotMemory.from_state(bad)
