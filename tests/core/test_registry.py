"""Backends by name (core/registry.py): adding a detector is one module and one register line;
unknown names, duplicates, lazy imports, missing extras and settings are checked."""

from __future__ import annotations

import doctest
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import obsgraph.core.registry as registry_module
from obsgraph.bench.graph_build import BuildConfig
from obsgraph.cli.main import main
from obsgraph.core.errors import BackendUnavailable, ConfigError
from obsgraph.core.registry import (
    CROP_EMBEDDERS,
    DETECTORS,
    ENVIRONMENTS,
    REASONERS,
    ROOM_CLASSIFIERS,
    SEGMENTERS,
    TEXT_EMBEDDERS,
    Registry,
)
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import HouseConfig, generate_house
from obsgraph.envs.embedded.render import RenderConfig
from obsgraph.envs.embedded.tour import TourConfig, record_tour
from obsgraph.graph.scene_graph import SceneGraph
from obsgraph.perception.text import HashedWordEmbedder

ALL = {
    "detector": DETECTORS,
    "crop embedder": CROP_EMBEDDERS,
    "text embedder": TEXT_EMBEDDERS,
    "room classifier": ROOM_CLASSIFIERS,
    "segmenter": SEGMENTERS,
    "reasoner": REASONERS,
    "environment": ENVIRONMENTS,
}

#: The whole of a new detector: its module (written under tmp_path by the test).
ONE_BOX_MODULE = '''
"""A trivial detector: one box, the middle of the frame, in every frame."""
import numpy as np

from obsgraph.core.observation import Detection


class OneBoxDetector:
    def detect(self, observation):
        height, width = observation.depth.shape
        box = (width // 4, height // 4, 3 * width // 4, 3 * height // 4)
        mask = np.zeros((height, width), bool)
        mask[box[1]:box[3], box[0]:box[2]] = True
        return [Detection(frame_index=observation.frame_index, mask=mask, box_xyxy=box, label="middle box",
                          confidence=0.9)]


def make_one_box_detector():
    return OneBoxDetector()
'''


def _write_module(folder: Path, name: str, text: str, monkeypatch: pytest.MonkeyPatch) -> str:
    """Write module ``name`` into ``folder``, put the folder on the import path, and forget the
    module afterwards (monkeypatch undoes both)."""
    (folder / f"{name}.py").write_text(textwrap.dedent(text), encoding="utf-8")
    monkeypatch.syspath_prepend(str(folder))
    monkeypatch.delitem(sys.modules, name, raising=False)
    return name


@pytest.fixture(scope="module")
def tour(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("registry-tour") / "tour"
    house = generate_house(2, HouseConfig(n_rooms=2))
    config = EmbeddedEnvConfig(rig=RigConfig(width=64, height=48), render=RenderConfig(backend="numpy"))
    with EmbeddedEnv(house, config) as env:
        record_tour(env, out, TourConfig(look_around_views=1, progress=False))
    return out


def test_a_new_detector_is_one_module_and_one_register_line(
    tour: Path, tmp_path: Path, capsys, monkeypatch: pytest.MonkeyPatch
) -> None:
    module = _write_module(tmp_path, "obsgraph_test_one_box", ONE_BOX_MODULE, monkeypatch)
    with DETECTORS.registered("one-box", f"{module}:make_one_box_detector", "one box in the middle of each frame"):
        assert "one-box" in DETECTORS.names() and module not in sys.modules  # registering imports nothing
        with pytest.raises(SystemExit):
            main(["build", "--help"])
        assert "one-box: one box in the middle of each frame" in " ".join(capsys.readouterr().out.split())
        assert module not in sys.modules  # nor does the help
        out = tmp_path / "graph"
        assert (
            main(["build", str(tour), "--out", str(out), "--detector", "one-box", "--max-frames", "8", "--no-progress"])
            == 0
        )
        assert module in sys.modules
        graph = SceneGraph.load(out)
        assert graph.objects and {obj.label for obj in graph.objects.values()} == {"middle box"}
        # the learned-detector flags are refused, as for the oracle
        assert (
            main(
                [
                    "build",
                    str(tour),
                    "--out",
                    str(tmp_path / "g2"),
                    "--detector",
                    "one-box",
                    "--detector-weights",
                    "w.pt",
                ]
            )
            == 2
        )
        assert "are for the learned detector" in capsys.readouterr().err
    assert "one-box" not in DETECTORS.names()
    with pytest.raises(SystemExit):  # argparse's choices follow the registry
        main(["build", str(tour), "--out", str(tmp_path / "g3"), "--detector", "one-box"])


def test_unknown_names_list_the_known_ones() -> None:
    with pytest.raises(ConfigError, match=r"unknown detector 'sam3'; known: oracle, yolo-world$"):
        DETECTORS.create("sam3")
    with pytest.raises(ConfigError, match=r"unknown crop embedder 'resnet'; known: histogram, clip"):
        BuildConfig(embedder="resnet")
    with pytest.raises(ConfigError, match=r"known: oracle, minilm"):
        BuildConfig(room_classifier="vlm")
    with pytest.raises(ConfigError, match=r"unknown reasoner 'gpt'; known: offline, openai"):
        REASONERS.takes("gpt", "ledger")
    with pytest.raises(ConfigError, match=r"known: \(none\)"):
        Registry[object]("thing").get_entry("x")


def test_duplicate_names_are_refused_and_unregister_undoes_register() -> None:
    with pytest.raises(ConfigError, match="already registered"):
        DETECTORS.register("oracle", "somewhere:else", "another oracle")
    assert DETECTORS.get_entry("oracle").factory == "obsgraph.perception.oracle:make_oracle_detector"
    things = Registry[str]("thing")
    things.register("a", lambda: "a", "the letter a")
    with pytest.raises(ConfigError, match="already registered"), things.registered("a", lambda: "b", "again"):
        pass
    assert things.create("a") == "a"
    assert things.unregister("a").description == "the letter a" and things.names() == ()
    with pytest.raises(ConfigError, match="unknown thing 'a'"):
        things.unregister("a")


@pytest.mark.parametrize("factory", ["no_colon", "module:", ":attribute", "a:b:c", 42])
def test_malformed_entries_are_refused(factory: object) -> None:
    with pytest.raises(ConfigError, match="factory"):
        Registry[object]("thing").register("x", factory, "an x")  # type: ignore[arg-type]


def test_entries_import_their_module_only_when_used(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    module = _write_module(
        tmp_path, "obsgraph_test_lazy", "def make(size=1):\n    return ['made'] * size\n", monkeypatch
    )
    things = Registry[list]("thing")
    things.register("lazy", f"{module}:make", "made on demand")
    things.get_entry("lazy")
    things.describe()
    assert module not in sys.modules
    assert things.create("lazy", size=2) == ["made", "made"] and module in sys.modules


def test_the_registry_module_imports_nothing_above_core() -> None:
    script = (
        "import sys, obsgraph.core.registry as r; r.DETECTORS.describe(); "
        "print(sorted(m for m in sys.modules if m.startswith('obsgraph.') and not m.startswith('obsgraph.core')))"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.strip() == "[]"


def test_a_missing_extra_raises_backend_unavailable_naming_it(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    module = _write_module(
        tmp_path,
        "obsgraph_test_heavy",
        "import obsgraph_test_absent_package\n\ndef make():\n    return 1\n",
        monkeypatch,
    )
    things = Registry[int]("detector")
    things.register("heavy", f"{module}:make", "needs a package that is not installed", extra="perception")
    with pytest.raises(BackendUnavailable, match=r"pip install 'obsgraph\[perception\]'") as caught:
        things.create("heavy")
    assert caught.value.extra == "perception" and "obsgraph_test_absent_package" in str(caught.value)
    things.register("custom", f"{module}:make", "with its own instructions", extra="habitat", install="build it")
    with pytest.raises(BackendUnavailable, match="not available: build it"):
        things.create("custom")
    things.register("core", f"{module}:make", "claims to need no extra")
    with pytest.raises(ModuleNotFoundError, match="obsgraph_test_absent_package"):  # a bug, not a missing extra
        things.create("core")
    things.register("typo", "obsgraph.perception.no_such_module:make", "a wrong module", extra="perception")
    with pytest.raises(ConfigError, match="no_such_module"):
        things.create("typo")
    things.register("renamed", "obsgraph.perception.oracle:make_no_detector", "a wrong attribute")
    with pytest.raises(ConfigError, match="has no 'make_no_detector'"):
        things.create("renamed")


def test_real_backends_report_their_missing_extras(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    weights = tmp_path / "yolov8s-worldv2.pt"
    weights.write_bytes(b"weights")
    monkeypatch.setitem(sys.modules, "ultralytics", None)  # as if not installed
    with pytest.raises(BackendUnavailable, match=r"obsgraph\[perception\]"):
        DETECTORS.create("yolo-world", classes=("chair",), weights_path=str(weights))
    monkeypatch.setitem(sys.modules, "openai", None)
    with pytest.raises(BackendUnavailable, match=r"obsgraph\[openai\]"):
        REASONERS.create("openai", base_url="http://127.0.0.1:9/v1")


def test_settings_are_checked_against_the_factory() -> None:
    with pytest.raises(ConfigError, match=r"detector 'oracle' needs the setting\(s\) \['labels'\]"):
        DETECTORS.create("oracle")
    with pytest.raises(ConfigError, match="unknown key"):  # the rest goes to OracleConfig, strictly
        DETECTORS.create("oracle", labels={1: "chair"}, miss_rat=0.1)
    assert DETECTORS.create("oracle", labels={1: "chair"}, miss_rate=0.25).config.miss_rate == 0.25
    things = Registry[str]("thing")
    things.register("plain", lambda *, colour="red": colour, "no catch-all")
    with pytest.raises(ConfigError, match=r"has no setting\(s\) \['size'\]; its settings: colour"):
        things.create("plain", size=3)
    things.register("positional", lambda colour, /: colour, "positional only")
    with pytest.raises(ConfigError, match="keyword settings"):
        things.create("positional")
    # takes: named settings only, not those a **settings catch-all would swallow
    assert DETECTORS.takes("oracle", "labels") and not DETECTORS.takes("oracle", "weights_path")
    assert DETECTORS.takes("yolo-world", "weights_path") and not DETECTORS.takes("yolo-world", "labels")
    assert CROP_EMBEDDERS.takes("clip", "pretrained") and not CROP_EMBEDDERS.takes("histogram", "pretrained")
    assert REASONERS.takes("offline", "visual_answerer") and not REASONERS.takes("openai", "visual_answerer")


def test_every_registered_name_and_factory() -> None:
    names = {kind: registry.names() for kind, registry in ALL.items()}
    assert names == {
        "detector": ("oracle", "yolo-world"),
        "crop embedder": ("histogram", "clip"),
        "text embedder": ("minilm", "words"),
        "room classifier": ("oracle", "minilm"),
        "segmenter": ("oracle", "sam"),
        "reasoner": ("offline", "openai"),
        "environment": ("embedded", "habitat"),
    }
    for kind, registry in ALL.items():
        assert registry.kind == kind
        for name in registry.names():
            assert callable(registry.get_factory(name))  # imports the module, never the heavy extra
            assert f"{name}: {registry.get_entry(name).description}" in registry.describe()


def test_light_backends_are_built_by_name() -> None:
    words = TEXT_EMBEDDERS.create("words", dim=8)
    assert isinstance(words, HashedWordEmbedder) and words(["a lamp"]).shape == (1, 9)
    assert CROP_EMBEDDERS.create("histogram", label_weight=0.0).dim == 640
    classifier = ROOM_CLASSIFIERS.create(
        "oracle", room_type_of_instance={3: "kitchen"}, room_types=("kitchen", "bedroom")
    )
    assert classifier.classify([(3, "stove")]).room_types == ("kitchen",)
    reasoner = REASONERS.create("offline", text_embedder=words)
    assert type(reasoner).__name__ == "OfflineReasoner"
    env = ENVIRONMENTS.create(
        "embedded",
        house=generate_house(0, HouseConfig(n_rooms=2)),
        rig={"width": 32, "height": 24},
        render={"backend": "numpy"},
    )
    with env:
        assert env.reset()[0].rgb.shape == (24, 32, 3)
    with pytest.raises(ConfigError, match="scene_dataset_root"):
        ENVIRONMENTS.create("habitat", scene_id="00800-TEEsavR23oF")


def test_the_docstring_examples_run() -> None:
    import obsgraph.perception.text as text

    for module in (registry_module, text):
        result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
        assert result.failed == 0 and result.attempted > 0
