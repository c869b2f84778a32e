"""Parallel benchmark runs (obsgraph.bench.parallel): local processes and Ray write the same
records as a sequential run, into one run folder, resumably."""

from __future__ import annotations

import io
import json
import pickle
import sys
from functools import partial
from pathlib import Path

import pytest
from tqdm import tqdm

from obsgraph.bench import parallel
from obsgraph.bench.parallel import RAY_LOCAL, Workers, run_house_in_worker, run_houses
from obsgraph.bench.results import CHECKSUM_KEY
from obsgraph.cli.main import main
from obsgraph.core.errors import ConfigError

#: Two tiny houses, so that two workers have one house each.
CLI = [
    "--suite",
    "embedded",
    "--houses",
    "2",
    "--seed",
    "0",
    "--rooms",
    "3",
    "--width",
    "64",
    "--height",
    "48",
    "--renderer",
    "numpy",
    "--max-steps",
    "2",
    "--text-embedder",
    "words",
    "--no-progress",
    "--questions-per-house",
    "2",
    "--method",
    "obsgraph,E2",
]
#: Fields that measure time, not behaviour.
TIMINGS = {"latency_s", CHECKSUM_KEY}


def records(out: Path) -> dict[str, dict]:
    """Every record of a run folder without its timings, by ``method/id``."""
    found = {}
    for path in sorted(out.glob("*/*.json")):
        data = json.loads(path.read_text())
        found[f"{path.parent.name}/{path.stem}"] = {k: v for k, v in data.items() if k not in TIMINGS}
    return found


@pytest.fixture(scope="module")
def sequential(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict]:
    out = tmp_path_factory.mktemp("sequential")
    assert main(["bench", "a-eqa", *CLI, "--out", str(out)]) == 0
    found = records(out)
    assert {key.split("-")[0] for key in found} == {"obsgraph/0", "obsgraph/1", "E2/0", "E2/1"}
    return found


def test_workers_are_checked() -> None:
    assert Workers().sequential and not Workers(n=2).sequential and not Workers(ray=RAY_LOCAL).sequential
    for bad in (
        {"n": 0},
        {"n": True},
        {"ray": ""},
        {"n": 2, "ray": RAY_LOCAL},
        {"cpus_per_task": 0.0},
        {"gpus_per_task": -1.0},
    ):
        with pytest.raises(ConfigError):
            Workers(**bad)


@pytest.mark.slow
def test_two_local_workers_write_the_records_of_a_sequential_run(sequential, tmp_path: Path) -> None:
    assert main(["bench", "a-eqa", *CLI, "--workers", "2", "--out", str(tmp_path)]) == 0
    assert records(tmp_path) == sequential
    assert main(["bench", "a-eqa", *CLI, "--workers", "2", "--out", str(tmp_path)]) == 0  # resumes: nothing left
    assert records(tmp_path) == sequential


@pytest.mark.slow
def test_a_parallel_run_resumes_a_run_stopped_half_way(sequential, tmp_path: Path) -> None:
    assert main(["bench", "a-eqa", *CLI, "--out", str(tmp_path)]) == 0
    for path in tmp_path.glob("*/1-*.json"):  # house 1 never ran
        path.unlink()
    assert main(["bench", "a-eqa", *CLI, "--workers", "2", "--out", str(tmp_path)]) == 0
    assert records(tmp_path) == sequential


@pytest.mark.slow
def test_ray_tasks_write_the_records_of_a_sequential_run(sequential, tmp_path: Path) -> None:
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        assert main(["bench", "a-eqa", *CLI, "--ray", "--out", str(tmp_path)]) == 0
    finally:
        ray.shutdown()
    assert records(tmp_path) == sequential


class _Counting:
    """A runner whose houses each make as many records as the house's number."""

    def __init__(self) -> None:
        self.ran: list[str] = []

    def run_house(self, house: str, bar: tqdm | None = None) -> int:
        self.ran.append(house)
        if bar is not None:
            bar.update(int(house))
        return int(house)


def _rebuild() -> _Counting:
    return _Counting()


def test_run_houses_counts_records_and_needs_a_rebuild_to_go_parallel() -> None:
    runner = _Counting()
    with tqdm(total=6, file=io.StringIO()) as bar:
        assert run_houses(["1", "2", "3"], runner, Workers(), None, bar) == 6
        assert bar.n == 6 and runner.ran == ["1", "2", "3"]
    with pytest.raises(ConfigError, match="rebuild"), tqdm(disable=True) as bar:
        run_houses(["1"], runner, Workers(n=2), None, bar)
    with tqdm(total=5, file=io.StringIO()) as bar:
        assert run_houses(["2", "3"], runner, Workers(n=2), _rebuild, bar) == 5 and bar.n == 5


def test_a_worker_builds_its_runner_once() -> None:
    rebuild = partial(_rebuild)
    assert run_house_in_worker(rebuild, "2") == 2 and run_house_in_worker(partial(_rebuild), "3") == 3
    assert parallel._WORKER_RUNNERS[pickle.dumps(rebuild)].ran == ["2", "3"]


def test_ray_without_the_extra_names_it_and_bad_worker_counts_are_usage_errors(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # as if not installed
    assert main(["bench", "a-eqa", *CLI, "--ray", "--out", str(tmp_path / "a")]) == 1
    assert "pip install 'obsgraph[ray]'" in capsys.readouterr().err
    assert main(["bench", "a-eqa", *CLI, "--workers", "0", "--out", str(tmp_path / "b")]) == 2
    assert "--workers must be an integer >= 1, got 0" in capsys.readouterr().err  # the flag, not Workers.n
    assert main(["bench", "a-eqa", *CLI, "--workers", "2", "--ray", "--out", str(tmp_path / "c")]) == 2
    assert "not both" in capsys.readouterr().err
