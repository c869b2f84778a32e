"""Fuzzing the readers of files a user hands over: a saved graph, a recorded episode, a run
folder's records. Each is fed 1,000 generated damaged variants of a valid file; every outcome
must be a correct result or a typed error (:class:`~obsgraph.core.errors.ObsGraphError`), never
another exception."""

from __future__ import annotations

import json
import shutil
import tempfile
import warnings
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from obsgraph.bench.results import ResultStore
from obsgraph.core.errors import ObsGraphError
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import HouseConfig, generate_house
from obsgraph.envs.embedded.render import RenderConfig
from obsgraph.envs.embedded.tour import TourConfig, record_tour
from obsgraph.envs.recorded import open_episode
from obsgraph.graph.io import GRAPH_FILE, load_graph
from obsgraph.cli.graph import BuildConfig, build_scene_graph

FUZZ = settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)

#: Any JSON value, small.
JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=12),
    lambda children: st.lists(children, max_size=3) | st.dictionaries(st.text(max_size=6), children, max_size=3),
    max_leaves=6,
)


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A tiny recorded tour and the graph built from it."""
    root = tmp_path_factory.mktemp("fuzz")
    house = generate_house(5, HouseConfig(n_rooms=2))
    config = EmbeddedEnvConfig(rig=RigConfig(width=48, height=36), render=RenderConfig(backend="numpy"))
    with EmbeddedEnv(house, config) as env:
        record_tour(env, root / "tour", TourConfig(look_around_views=1, progress=False), overwrite=True)
    builder, _ = build_scene_graph(open_episode(root / "tour", max_frames=12), BuildConfig(room_classifier="oracle"),
                                   progress=False)
    builder.graph.save(root / "graph")
    return root / "tour", root / "graph"


def _paths(value: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every path to a value inside a JSON document."""
    found = [prefix]
    if isinstance(value, dict):
        for key, child in value.items():
            found += _paths(child, (*prefix, key))
    elif isinstance(value, list):
        for index, child in enumerate(value[:4]):
            found += _paths(child, (*prefix, index))
    return found


def _replaced(document: Any, path: tuple[Any, ...], new: Any) -> Any:
    if not path:
        return new
    copy = document.copy() if isinstance(document, (dict, list)) else document
    copy[path[0]] = _replaced(document[path[0]], path[1:], new)
    return copy


def damaged(text: str) -> st.SearchStrategy[str]:
    """Variants of a JSON document: one value replaced by any JSON value, a key dropped, the text
    cut short, or bytes of it changed."""
    document = json.loads(text)
    paths = _paths(document)[1:]

    def replace_value(args: tuple[int, Any]) -> str:
        return json.dumps(_replaced(document, paths[args[0] % len(paths)], args[1]))

    keyed = [p for p in paths if isinstance(p[-1], str)]

    def drop_key(index: int) -> str:
        path = keyed[index % len(keyed)]
        copy = json.loads(text)
        target = copy
        for step in path[:-1]:
            target = target[step]
        target.pop(path[-1], None)
        return json.dumps(copy)

    def cut(index: int) -> str:
        return text[: index % max(1, len(text))]

    def flip(args: tuple[int, str]) -> str:
        index = args[0] % max(1, len(text))
        return text[:index] + args[1] + text[index + 1:]

    return st.one_of(
        st.tuples(st.integers(0, 10**6), JSON_VALUES).map(replace_value),
        st.integers(0, 10**6).map(drop_key),
        st.integers(0, 10**6).map(cut),
        st.tuples(st.integers(0, 10**6), st.sampled_from(list('{}[]",:0-e.\\ \x00n'))).map(flip),
    )


def _variant_folder(source: Path, name: str, text: str) -> Path:
    folder = Path(tempfile.mkdtemp())
    shutil.copytree(source, folder / "copy")
    (folder / "copy" / name).write_text(text)
    return folder


def test_a_damaged_graph_json_loads_or_is_a_typed_error(saved: tuple[Path, Path]) -> None:
    _, graph = saved
    original = (graph / GRAPH_FILE).read_text()

    @FUZZ
    @given(damaged(original))
    def check(text: str) -> None:
        folder = _variant_folder(graph, GRAPH_FILE, text)
        try:
            load_graph(folder / "copy")
        except ObsGraphError:
            pass
        finally:
            shutil.rmtree(folder)

    check()


def test_a_damaged_episode_reads_or_is_a_typed_error(saved: tuple[Path, Path]) -> None:
    tour, _ = saved
    original = (tour / "episode.json").read_text()

    @FUZZ
    @given(damaged(original))
    def check(text: str) -> None:
        folder = _variant_folder(tour, "episode.json", text)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                for _ in open_episode(folder / "copy", max_frames=2):
                    pass
        except ObsGraphError:
            pass
        finally:
            shutil.rmtree(folder)

    check()


@FUZZ
@given(st.binary(max_size=300) | st.text(max_size=300).map(lambda t: t.encode("utf-8", "surrogatepass")))
def test_a_damaged_result_record_is_redone_or_a_typed_error(payload: bytes) -> None:
    folder = Path(tempfile.mkdtemp())
    try:
        (folder / "obsgraph").mkdir()
        (folder / "obsgraph" / "1000-000.json").write_bytes(payload)
        store = ResultStore(folder)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            assert isinstance(store.has("obsgraph", "1000-000"), bool)
        try:
            store.results("obsgraph")
        except ObsGraphError:
            pass
    finally:
        shutil.rmtree(folder)
