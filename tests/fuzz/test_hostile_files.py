"""Fuzzing the readers of files a user hands over: a saved graph, a recorded episode, a run
folder's records. Each is fed 1,000 generated damaged variants of a valid file; every outcome
must be a correct result or a typed error (:class:`~obsgraph.core.errors.ObsGraphError`), never
another exception, and a changed result record is never trusted. (The recorded-dataset readers
are fuzzed in :mod:`test_hostile_datasets`.)"""

from __future__ import annotations

import json
import shutil
import tempfile
import warnings
from pathlib import Path

import pytest
from helpers.json_damage import damaged
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from obsgraph.bench.graph_build import BuildConfig, build_scene_graph
from obsgraph.bench.results import CHECKSUM_KEY, QueryRecord, QuestionResult, ResultStore
from obsgraph.core.errors import ObsGraphError
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import HouseConfig, generate_house
from obsgraph.envs.embedded.render import RenderConfig
from obsgraph.envs.embedded.tour import TourConfig, record_tour
from obsgraph.envs.recorded import open_episode
from obsgraph.graph.io import GRAPH_FILE, load_graph

FUZZ = settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A tiny recorded tour and the graph built from it."""
    root = tmp_path_factory.mktemp("fuzz")
    house = generate_house(5, HouseConfig(n_rooms=2))
    config = EmbeddedEnvConfig(rig=RigConfig(width=48, height=36), render=RenderConfig(backend="numpy"))
    with EmbeddedEnv(house, config) as env:
        record_tour(env, root / "tour", TourConfig(look_around_views=1, progress=False), overwrite=True)
    builder, _ = build_scene_graph(
        open_episode(root / "tour", max_frames=12), BuildConfig(room_classifier="oracle"), progress=False
    )
    builder.graph.save(root / "graph")
    return root / "tour", root / "graph"


def _variant_folder(source: Path, name: str, text: str) -> Path:
    folder = Path(tempfile.mkdtemp())
    shutil.copytree(source, folder / "copy")
    (folder / "copy" / name).write_text(text)
    return folder


@pytest.mark.slow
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


@pytest.mark.slow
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
def test_a_damaged_result_record_is_set_aside_and_redone(payload: bytes) -> None:
    folder = Path(tempfile.mkdtemp())
    try:
        (folder / "obsgraph").mkdir()
        (folder / "obsgraph" / "1000-000.json").write_bytes(payload)
        store = ResultStore(folder)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            assert not store.has("obsgraph", "1000-000")  # no generated payload carries a valid checksum
        assert (folder / "obsgraph" / "1000-000.json.damaged").is_file() and store.results("obsgraph") == ()
    finally:
        shutil.rmtree(folder)


def test_a_changed_result_record_is_never_trusted(tmp_path_factory: pytest.TempPathFactory) -> None:
    """A checksummed record, damaged: it is either kept with exactly its written content, or moved
    aside (and its question redone); a record that reads back different is never kept."""
    original = QuestionResult(
        question_id="1000-000",
        method="obsgraph",
        scene="1000",
        question="Is there a sofa?",
        category="object recognition",
        kind="presence",
        answer="yes",
        reference="yes",
        extra_answers=("a sofa",),
        score=100.0,
        correct=True,
        judge="exact",
        answer_reason="seen in V3",
        rooms=("R1",),
        classes=("sofa",),
        views=("V3",),
        objects=("O2",),
        retrieved_objects=("O2",),
        images_given=2,
        queries=(QueryRecord("answer", "offline", None, None, 2),),
        llm_calls=0,
        llm_images=0,
        input_tokens=7,
        output_tokens=3,
        latency_s=0.25,
    )
    store = ResultStore(tmp_path_factory.mktemp("records"))
    path = store.write(original)
    text = path.read_text()
    assert CHECKSUM_KEY in json.loads(text)

    @FUZZ
    @given(damaged(text))
    def check(variant: str) -> None:
        path.write_text(variant, encoding="utf-8", errors="surrogatepass")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            kept = store.has("obsgraph", "1000-000")
        if kept:
            assert store.get("obsgraph", "1000-000") == original and store.results("obsgraph") == (original,)
        else:
            assert not path.exists() and path.with_name(path.name + ".damaged").is_file()
            assert store.results("obsgraph") == ()

    check()
