"""The view layer: Eq. 1 clustering, representative views, coverage, incremental updates."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from obsgraph.core import ConfigError, FormatError, NodeNotFound, config_from_dict, config_to_dict
from obsgraph.graph.views import (
    CovisHierarchy,
    IncrementalViewLayer,
    ViewLayer,
    ViewLayerConfig,
    ViewSelector,
    ViewSelectorState,
    assign_representative_views,
    build_view_layer,
    cluster_covisibility,
    covisibility_coverage,
    visibility_matrix,
)

# ---------------------------------------------------------------------------------------------
# helpers: an independent brute-force Eq. 1 and the invariants every hierarchy must satisfy
# ---------------------------------------------------------------------------------------------


def _column_views(m: np.ndarray) -> list[frozenset[int]]:
    return [frozenset(np.flatnonzero(m[:, o]).tolist()) for o in range(m.shape[1])]


def _brute_force_merges(m: np.ndarray) -> list[tuple[tuple[int, int], frozenset[int]]]:
    """Eq. 1 by exhaustive search at every step: [(children ids, V)] in merge order."""
    n = m.shape[1]
    seen = dict(enumerate(_column_views(m)))
    views = dict(seen)
    objects = {o: frozenset((o,)) for o in range(n)}
    active, merges = list(range(n)), []
    while True:
        best = None
        for a, b in itertools.combinations(active, 2):
            shared = len(seen[a] & seen[b])
            if shared:
                key = (-shared / len(views[a] | views[b]), *sorted((min(objects[a]), min(objects[b]))))
                if best is None or key < best[0]:
                    best = (key, a, b)
        if best is None:
            return merges
        _, a, b = best
        if min(objects[b]) < min(objects[a]):
            a, b = b, a
        new = n + len(merges)
        seen[new], views[new], objects[new] = seen[a] | seen[b], seen[a] & seen[b], objects[a] | objects[b]
        merges.append(((a, b), views[new]))
        active = [c for c in active if c not in (a, b)] + [new]


def _check_hierarchy(h: CovisHierarchy, m: np.ndarray) -> None:
    n = m.shape[1]
    columns = _column_views(m)
    assert (h.n_views, h.n_objects) == m.shape
    seen: list[frozenset[int]] = []
    for cid, cluster in enumerate(h.clusters):
        assert cluster.id == cid
        if cid < n:
            assert cluster.objects == {cid} and cluster.children == () and cluster.merge_rank is None
            assert cluster.height == 0 and cluster.views == columns[cid] and cluster.is_leaf
            seen.append(columns[cid])
            continue
        a, b = cluster.children
        assert cluster.merge_rank == cid - n and a < cid and b < cid
        assert min(h.clusters[a].objects) < min(h.clusters[b].objects)
        assert cluster.objects == h.clusters[a].objects | h.clusters[b].objects
        assert not h.clusters[a].objects & h.clusters[b].objects
        assert cluster.views == seen[a] & seen[b] and cluster.views, "V = U(A) ∩ U(B), non-empty (Sim > 0)"
        assert cluster.height == 1 + max(h.clusters[a].height, h.clusters[b].height)
        assert h.parents[a] == cid and h.parents[b] == cid
        seen.append(seen[a] | seen[b])
    assert h.roots == tuple(cid for cid, parent in enumerate(h.parents) if parent is None)
    root_objects = [h.clusters[r].objects for r in h.roots]
    assert sum(map(len, root_objects)) == n and frozenset().union(*root_objects) == set(range(n))
    for r1, r2 in itertools.combinations(h.roots, 2):
        assert not seen[r1] & seen[r2], "clustering stops only when no two trees share a view"


def _check_layer(layer: ViewLayer, m: np.ndarray, threshold: float) -> None:
    h = layer.hierarchy
    owners: dict[int, int] = {}
    for cid, view in enumerate(layer.view_of_cluster):
        if view is not None:
            assert view in h.clusters[cid].views, "a representative view is in V(C)"
            assert view not in owners, "each selected view represents one cluster"
            owners[view] = cid
    assert layer.selected_views == tuple(sorted(owners))
    for entry in layer.selected:
        assert entry.cluster == owners[entry.view]
        assert entry.represented_objects == h.clusters[entry.cluster].objects
        assert entry.seen_objects == set(np.flatnonzero(m[entry.view]).tolist())
    for cid in range(len(h.clusters)):
        ancestor = h.parents[cid]
        while ancestor is not None and layer.view_of_cluster[ancestor] is None:
            ancestor = h.parents[ancestor]
        assert layer.parent_of_cluster[cid] == ancestor
    shown = m[list(layer.selected_views)].any(axis=0) if layer.selected else np.zeros(m.shape[1], bool)
    assert layer.uncovered_objects == set(np.flatnonzero(~shown).tolist())
    if threshold > 0:
        assert layer.uncovered_objects == set(np.flatnonzero(~m.any(axis=0)).tolist()), "detected objects stay shown"
    assert layer.stats.n_selected_views == len(layer.selected)
    assert layer.stats.n_pruned_clusters == sum(v is None for v in layer.view_of_cluster)
    assert layer.stats.covisibility_coverage == pytest.approx(covisibility_coverage(m, layer.selected_views))


def _random_embeddings(m: np.ndarray, seed: int, dim: int = 6) -> dict[tuple[int, int], np.ndarray]:
    rng = np.random.default_rng(seed)
    views, objects = np.nonzero(m)
    return {(v, o): rng.normal(size=dim) for v, o in zip(views.tolist(), objects.tolist(), strict=True)}


matrices = arrays(np.bool_, st.tuples(st.integers(0, 7), st.integers(0, 9)))


# ---------------------------------------------------------------------------------------------
# Eq. 1, by hand
# ---------------------------------------------------------------------------------------------


def test_eq1_three_objects_by_hand() -> None:
    m = np.array([[1, 1, 0], [0, 1, 1], [1, 1, 1]], dtype=bool)
    # U(o0) = {v0, v2}, U(o1) = {v0, v1, v2}, U(o2) = {v1, v2}; leaves have V = U.
    # Sim(o0, o1) = |{v0, v2}| / |{v0, v1, v2}| = 2/3, Sim(o1, o2) = |{v1, v2}| / 3 = 2/3,
    # Sim(o0, o2) = |{v2}| / 3 = 1/3. The 2/3 tie goes to the pair with object 0: C3 = {o0, o1},
    # V(C3) = U(o0) ∩ U(o1) = {v0, v2}, U(C3) = {v0, v1, v2}.
    # Sim(C3, o2) = |U(C3) ∩ U(o2)| / |V(C3) ∪ V(o2)| = |{v1, v2}| / |{v0, v1, v2}| = 2/3:
    # C4 = {o0, o1, o2} with V(C4) = {v1, v2} (v1 sees o1 of C3 and o2: child-aware).
    h = cluster_covisibility(m)
    assert [c.children for c in h.clusters[3:]] == [(0, 1), (3, 2)]
    assert [c.views for c in h.clusters[3:]] == [{0, 2}, {1, 2}]
    assert [c.height for c in h.clusters] == [0, 0, 0, 1, 2]
    assert [c.merge_rank for c in h.clusters] == [None, None, None, 0, 1]
    assert h.roots == (4,) and h.parents == (3, 3, 4, 4, None)
    _check_hierarchy(h, m)


FOUR = np.array([[1, 1, 1, 1], [0, 1, 0, 1], [0, 0, 0, 1], [0, 1, 1, 1]], dtype=bool)


def test_eq1_child_aware_denominator_changes_the_merge_order() -> None:
    # U(o0) = {v0}, U(o1) = {v0, v1, v3}, U(o2) = {v0, v3}, U(o3) = {v0, v1, v2, v3}.
    # Leaf Sims (Jaccard, V = U): (0,1) 1/3, (0,2) 1/2, (0,3) 1/4, (1,2) 2/3, (1,3) 3/4, (2,3) 1/2.
    # 1. C4 = {o1, o3}: U = {v0..v3}, V = U(o1) ∩ U(o3) = {v0, v1, v3}.
    # 2. Sim(C4, o0) = |{v0}| / |{v0, v1, v3}| = 1/3; Sim(C4, o2) = |{v0, v3}| / |{v0, v1, v3}|
    #    = 2/3; Sim(o0, o2) = 1/2. C5 = {o1, o2, o3}, V = {v0, v3}. (With U in the denominator
    #    Sim(C4, o2) would be 2/4 and lose the tie with Sim(o0, o2) = 1/2 to object 0.)
    # 3. Sim(C5, o0) = |{v0}| / |{v0, v3}| = 1/2: C6 = everything, V = {v0}.
    h = cluster_covisibility(FOUR)
    assert [c.children for c in h.clusters[4:]] == [(1, 3), (4, 2), (0, 5)]
    assert [c.views for c in h.clusters[4:]] == [{0, 1, 3}, {0, 3}, {0}]
    assert [c.objects for c in h.clusters[4:]] == [{1, 3}, {1, 2, 3}, {0, 1, 2, 3}]
    assert [c.height for c in h.clusters[4:]] == [1, 2, 3]
    assert h.roots == (6,) and h.n_merges == 3
    _check_hierarchy(h, FOUR)


def test_objects_sharing_no_view_stay_separate_trees() -> None:
    # {o0, o1} are seen together, {o2, o3} together, o4 never: three trees.
    # Sim(o2, o3) = |{v1}| / |{v1}| = 1 comes before Sim(o0, o1) = |{v0}| / |{v0, v2}| = 1/2.
    m = np.array([[1, 1, 0, 0, 0], [0, 0, 1, 1, 0], [1, 0, 0, 0, 0]], dtype=bool)
    h = cluster_covisibility(m)
    assert h.roots == (4, 5, 6)
    assert [h.clusters[r].objects for r in h.roots] == [{4}, {2, 3}, {0, 1}]
    assert h.clusters[5].views == {1} and h.clusters[6].views == {0} and h.clusters[4].views == frozenset()
    assert h.find_parent(4) is None and h.find_parent(0) == 6
    with pytest.raises(NodeNotFound):
        h.get_cluster(7)


def test_sparse_and_dense_input_agree_and_bad_input_is_a_format_error() -> None:
    assert cluster_covisibility(sp.csc_matrix(FOUR.astype(np.float32) * 0.7)) == cluster_covisibility(FOUR)
    assert cluster_covisibility(FOUR.astype(np.int8)) == cluster_covisibility(FOUR)
    for bad in (
        np.zeros((2, 2, 2), bool),
        np.array([[0.5, 1.0]]),
        np.array([["a"]]),
        sp.csr_matrix(np.array([[-1.0]])),
    ):
        with pytest.raises(FormatError):
            cluster_covisibility(bad)
    explicit_zero = sp.csr_matrix((np.array([0.0, 1.0]), np.array([0, 1]), np.array([0, 2])), shape=(1, 2))
    assert visibility_matrix(explicit_zero).nnz == 1


@settings(max_examples=150, deadline=None)
@given(matrices)
def test_hierarchy_invariants_and_brute_force_eq1_on_random_matrices(m: np.ndarray) -> None:
    h = cluster_covisibility(m)
    _check_hierarchy(h, m)
    assert [(c.children, c.views) for c in h.clusters[h.n_objects :]] == _brute_force_merges(m)
    assert cluster_covisibility(m) == h, "deterministic"


# ---------------------------------------------------------------------------------------------
# representative views
# ---------------------------------------------------------------------------------------------


def test_representative_views_by_hand() -> None:
    # Crops in v0, v1, v2 look alike ([1, 0]); v3 sees everything from another side ([0, 1]);
    # v2 sees o3 half-way ([0.6, 0.8]). τ = 0.9. Order: C6, C5, C4, then o0 … o3.
    # C6 (V = {v0}): nothing selected, score 0 -> v0.
    # C5 ({o1,o2,o3}, V = {v0, v3}): v0 taken; v3 vs v0 (shares o1..o3): cos([0,1],[1,0]) = 0 -> v3.
    # C4 ({o1,o3}, V = {v0, v1, v3}): only v1 free; cos to v0 = 1 -> pruned.
    # o0: its only view is taken -> pruned. o1: v1 vs v0 = 1 -> pruned. o2: v0, v3 taken -> pruned.
    # o3: v1 scores max(cos to v0 = 1, to v3 = 0) = 1; v2 scores max(0.6, 0.8) = 0.8 < 0.9 -> v2.
    crops = {(v, o): [1.0, 0.0] for v in range(3) for o in range(4) if FOUR[v, o]}
    crops.update({(3, o): [0.0, 1.0] for o in (1, 2, 3)})
    crops[(2, 3)] = [0.6, 0.8]
    layer = build_view_layer(FOUR, crops, ViewLayerConfig(similarity_threshold=0.9))
    assert layer.view_of_cluster == (None, None, None, 2, None, 3, 0)
    assert layer.selected_views == (0, 2, 3)
    assert [(s.view, s.cluster, s.represented_objects) for s in layer.selected] == [
        (0, 6, {0, 1, 2, 3}),
        (2, 3, {3}),
        (3, 5, {1, 2, 3}),
    ]
    # Tree links skip the pruned C4: o1 -> C5, o3 -> C5 … and o0 -> C6.
    assert layer.parent_of_cluster == (6, 5, 5, 5, 5, 6, None)
    assert layer.is_pruned(4) and not layer.is_pruned(5)
    assert layer.stats.covisibility_coverage == 1.0 and layer.uncovered_objects == frozenset()
    _check_layer(layer, FOUR, 0.9)
    # The same table as a callable gives the same layer.
    assert build_view_layer(FOUR, lambda v, o: crops.get((v, o)), ViewLayerConfig(similarity_threshold=0.9)) == layer


def test_indicator_descriptors_without_embeddings() -> None:
    # Without embeddings a view's descriptor is the set of the cluster's objects it shows.
    # C6 -> v0 (sees everything); every other candidate shows a subset of what v0 shows of
    # its cluster with cosine >= 0.9? C5: v3 shows {o1,o2,o3} like v0 -> 1 -> pruned; all pruned.
    layer = build_view_layer(FOUR)
    assert layer.selected_views == (0,)
    # With τ = 0 nothing is kept: every score is >= 0.
    empty = build_view_layer(FOUR, config=ViewLayerConfig(similarity_threshold=0.0))
    assert empty.selected == () and empty.uncovered_objects == {0, 1, 2, 3} and empty.stats.covisibility_coverage == 0.0


@settings(max_examples=60, deadline=None)
@given(matrices, st.integers(0, 2**16))
def test_threshold_one_prunes_only_clusters_without_a_free_candidate(m: np.ndarray, seed: int) -> None:
    layer = build_view_layer(m, _random_embeddings(m, seed), ViewLayerConfig(similarity_threshold=1.0))
    _check_layer(layer, m, 1.0)
    selected = set(layer.selected_views)
    for cluster, view in zip(layer.hierarchy.clusters, layer.view_of_cluster, strict=True):
        if view is None:
            assert cluster.views <= selected, "pruned with τ = 1 only when every candidate was taken"


@settings(max_examples=60, deadline=None)
@given(matrices, st.integers(0, 2**16), st.sampled_from([0.0, 0.3, 0.9]))
def test_assignment_invariants_on_random_matrices(m: np.ndarray, seed: int, threshold: float) -> None:
    config = ViewLayerConfig(similarity_threshold=threshold)
    layer = assign_representative_views(cluster_covisibility(m), m, _random_embeddings(m, seed), config)
    _check_layer(layer, m, threshold)
    assert build_view_layer(m, _random_embeddings(m, seed), config) == layer


def test_low_threshold_keeps_fewer_views_than_high() -> None:
    m, crops = _scene(120, 50, seed=3)
    stats = [build_view_layer(m, crops, ViewLayerConfig(similarity_threshold=t)).stats for t in (0.05, 0.9, 1.0)]
    assert stats[0].n_selected_views < stats[1].n_selected_views <= stats[2].n_selected_views
    assert stats[0].n_pruned_clusters > 0.9 * stats[0].n_clusters and stats[0].n_uncovered_objects == 0


def test_bad_embeddings_and_configs_are_typed_errors() -> None:
    h = cluster_covisibility(FOUR)
    for crops in (
        {(0, 0): [np.nan, 1.0]},
        {(0, 0): [0.0, 0.0]},
        {(0, 0): [1.0, 0.0], (0, 1): [1.0, 0.0, 0.0]},
        {(0, 0): [[1.0]]},
    ):
        with pytest.raises(FormatError):
            assign_representative_views(h, FOUR, crops)
    with pytest.raises(FormatError):
        assign_representative_views(h, FOUR[:3], None)
    with pytest.raises(FormatError):
        assign_representative_views(h, FOUR, 42)  # type: ignore[arg-type]
    for bad in ({"similarity_threshold": 1.5}, {"fixed_height": 0}, {"tau": 0.5}):
        with pytest.raises(ConfigError):
            config_from_dict(ViewLayerConfig, bad)
    assert config_to_dict(config_from_dict(ViewLayerConfig, {"similarity_threshold": 0.8})) == {
        "similarity_threshold": 0.8,
        "fixed_height": 3,
    }


# ---------------------------------------------------------------------------------------------
# co-visibility coverage
# ---------------------------------------------------------------------------------------------


def test_covisibility_coverage_by_hand() -> None:
    # v0 {o0,o1}, v1 {o1,o2}, v2 {o2,o3}, v3 {o0,o1,o2}: co-visible pairs (0,1) (1,2) (2,3) (0,2).
    m = np.array([[1, 1, 0, 0], [0, 1, 1, 0], [0, 0, 1, 1], [1, 1, 1, 0]], dtype=bool)
    assert covisibility_coverage(m, [3]) == 3 / 4  # (0,1) (1,2) (0,2)
    assert covisibility_coverage(m, [0, 2]) == 2 / 4  # (0,1) (2,3)
    assert covisibility_coverage(m, [0, 0, 1]) == 2 / 4  # duplicates count once
    assert covisibility_coverage(m, []) == 0.0
    assert covisibility_coverage(m, range(4)) == 1.0
    assert covisibility_coverage(np.eye(3, dtype=bool), [0]) == 1.0  # no pair to cover
    with pytest.raises(FormatError):
        covisibility_coverage(m, [4])


# ---------------------------------------------------------------------------------------------
# incremental updates
# ---------------------------------------------------------------------------------------------


def _scene(
    n_objects: int, n_views: int, seed: int, noise: float = 0.2
) -> tuple[np.ndarray, dict[tuple[int, int], np.ndarray]]:
    """A walk through a room of objects; each view sees 5-30 objects near where it looks.

    Columns are ordered by first sighting, so prefixes of rows are growing scenes."""
    rng = np.random.default_rng(seed)
    side = np.sqrt(n_objects / 0.67)
    objects_xy = rng.uniform(0, side, (n_objects, 2))
    lanes = max(1, int(side / 3))
    t = np.linspace(0, 1, n_views)
    lane = np.minimum((t * lanes).astype(int), lanes - 1)
    along = np.where(lane % 2 == 0, t * lanes - lane, 1 - (t * lanes - lane)) * side
    heading = np.where(lane % 2 == 0, 0.0, np.pi) + rng.normal(0, 0.8, n_views)
    look = np.stack([along, (lane + 0.5) * side / lanes], 1) + 1.5 * np.stack([np.cos(heading), np.sin(heading)], 1)
    rows = [np.argsort(np.linalg.norm(objects_xy - p, axis=1))[: rng.integers(5, 31)] for p in look]
    order = list(dict.fromkeys(int(o) for row in rows for o in row))
    column = {o: i for i, o in enumerate(order)}
    m = np.zeros((n_views, len(order)), dtype=bool)
    for v, row in enumerate(rows):
        m[v, [column[int(o)] for o in row]] = True
    base = rng.normal(size=(len(order), 16))
    views, objects = np.nonzero(m)
    crops = {
        (v, o): base[o] + noise * rng.normal(size=16) for v, o in zip(views.tolist(), objects.tolist(), strict=True)
    }
    return m, crops


def _prefix(m: np.ndarray, n_views: int) -> np.ndarray:
    seen = np.flatnonzero(m[:n_views].any(axis=0))
    return m[:n_views, : (seen.max() + 1 if seen.size else 0)]


@settings(max_examples=80, deadline=None)
@given(matrices, st.integers(0, 2**16), st.sampled_from([0.5, 0.95]))
def test_first_update_from_empty_is_the_full_build(m: np.ndarray, seed: int, threshold: float) -> None:
    config = ViewLayerConfig(similarity_threshold=threshold)
    crops = _random_embeddings(m, seed)
    layer = IncrementalViewLayer(config)
    delta = layer.update(m, crops)
    assert layer.layer == build_view_layer(m, crops, config)
    assert delta.added_views == layer.layer.selected_views and delta.removed_views == ()


@settings(max_examples=60, deadline=None)
@given(st.lists(matrices, min_size=1, max_size=4), st.integers(0, 2**16), st.sampled_from([1, 2, 3]))
def test_incremental_invariants_under_arbitrary_growth(steps: list[np.ndarray], seed: int, fixed_height: int) -> None:
    """Each step may add rows and columns and also change old entries (re-association)."""
    layer = IncrementalViewLayer(ViewLayerConfig(similarity_threshold=0.9, fixed_height=fixed_height))
    shape = (0, 0)
    for step in steps:
        shape = (max(shape[0], step.shape[0]), max(shape[1], step.shape[1]))
        m = np.zeros(shape, dtype=bool)
        m[: step.shape[0], : step.shape[1]] = step
        before = set(layer.layer.selected_views)
        delta = layer.update(sp.csr_matrix(m), _random_embeddings(m, seed))
        _check_hierarchy(layer.hierarchy, m)
        _check_layer(layer.layer, m, 0.9)
        after = set(layer.layer.selected_views)
        assert set(delta.added_views) == after - before and set(delta.removed_views) == before - after
        assert layer.selection == layer.layer.selection


def test_incremental_keeps_fixed_subtrees_and_rejects_shrinking() -> None:
    m, crops = _scene(150, 60, seed=4)
    layer = IncrementalViewLayer()
    layer.update(_prefix(m, 57), crops)
    old = layer.hierarchy
    grown = _prefix(m, 60)
    touched = set(np.flatnonzero(grown[57:].any(axis=0)).tolist())
    delta = layer.update(grown, crops)
    kept = {(c.objects, c.views) for c in layer.hierarchy.clusters}
    fixed = [c for c in old.clusters if c.height >= 3 and not c.objects & touched]
    assert fixed and all((c.objects, c.views) in kept for c in fixed), "untouched subtrees of height >= 3 survive"
    assert 0 < delta.n_dissolved_clusters < old.n_merges and delta.n_units < grown.shape[1] / 2
    assert set(delta.changed_clusters) <= set(range(len(layer.hierarchy.clusters)))
    with pytest.raises(FormatError):
        layer.update(grown[:-1], crops)


def test_a_bad_embedding_met_during_an_update_leaves_the_layer_as_it_was() -> None:
    m, crops = _scene(150, 60, seed=4)
    layer = IncrementalViewLayer()
    layer.update(_prefix(m, 57), crops)
    before, state = layer.layer, layer.to_state()
    with pytest.raises(FormatError):
        layer.update(_prefix(m, 60), lambda v, o: [np.nan] * 16 if v >= 57 else crops.get((v, o)))
    assert layer.layer == before
    assert layer.update(_prefix(m, 60), crops) == IncrementalViewLayer.from_state(state).update(_prefix(m, 60), crops)


def test_incremental_tracks_the_full_rebuild_on_a_growing_scene() -> None:
    # Three new frames per step; compare with a full rebuild every 20 frames. The greedy layer
    # is chaotic (a 2 % embedding perturbation moves a full build's coverage by up to ~1.5
    # points), so the bounds are on the mean gap, with a looser bound per checkpoint.
    m, crops = _scene(300, 120, seed=1)
    layer = IncrementalViewLayer()
    coverage_gaps, view_ratios = [], []
    for n_views in range(3, 121, 3):
        layer.update(_prefix(m, n_views), crops)
        if n_views % 20 == 0:
            full = build_view_layer(_prefix(m, n_views), crops).stats
            incremental = layer.layer.stats
            coverage_gaps.append(abs(incremental.covisibility_coverage - full.covisibility_coverage))
            view_ratios.append(incremental.n_selected_views / full.n_selected_views)
    assert np.mean(coverage_gaps) <= 0.02 and max(coverage_gaps) <= 0.04
    assert 0.9 <= min(view_ratios) and max(view_ratios) <= 1.1


def test_view_layer_is_a_view_selector() -> None:
    layer = IncrementalViewLayer()
    assert isinstance(layer, ViewSelector)
    selection = layer.select_views(FOUR, agent_xy=[0.0, 0.0])
    assert selection == build_view_layer(FOUR).selection
    assert selection.view_indices == (0,) and selection.find_view(0) is not None and selection.find_view(1) is None
    assert selection.views[0].seen_objects == {0, 1, 2, 3}


def test_state_round_trip_is_exact_and_malformed_states_are_format_errors() -> None:
    m, crops = _scene(120, 40, seed=5)
    layer = IncrementalViewLayer(ViewLayerConfig(similarity_threshold=0.8, fixed_height=2))
    for n_views in (20, 30):
        layer.update(_prefix(m, n_views), crops)
    state = layer.to_state()
    arrays = {name: np.array(values) for name, values in state.arrays.items()}  # as if read back from disk
    restored = IncrementalViewLayer.from_state(ViewSelectorState(arrays, dict(state.document)))
    assert restored.config == layer.config and restored.layer == layer.layer
    assert restored.update(_prefix(m, 40), crops) == layer.update(_prefix(m, 40), crops)
    assert restored.layer == layer.layer
    broken = [
        ViewSelectorState(arrays, {**state.document, "format": "3dmem-snapshots"}),
        ViewSelectorState(arrays, {**state.document, "version": 99}),
        ViewSelectorState(arrays, {**state.document, "extra": 1}),
        ViewSelectorState({**arrays, "merge_children": arrays["merge_children"][:, :1]}, state.document),
        ViewSelectorState({**arrays, "cluster_views": np.full_like(arrays["cluster_views"], 0)}, state.document),
        ViewSelectorState({k: v for k, v in arrays.items() if k != "visibility_indices"}, state.document),
        ViewSelectorState({**arrays, "visibility_indices": arrays["visibility_indices"] + 10_000}, state.document),
    ]
    for bad in broken:
        with pytest.raises(FormatError):
            IncrementalViewLayer.from_state(bad)
