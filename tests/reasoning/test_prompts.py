"""Prompt files: every one loads with a header, renders strictly, and is hashed by its content."""

from __future__ import annotations

import hashlib
import json
from importlib import resources
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.reasoning.prompts import list_prompts, load_prompt, parse_prompt

PROMPTS_DIR = Path(str(resources.files("obsgraph.reasoning").joinpath("prompts")))

#: The prompts the project's issue asks for (the queries of the loop, the judge, 3D-Mem's two).
EXPECTED = {
    "classify_room",
    "select_rooms",
    "select_classes",
    "select_objects",
    "check_termination",
    "choose_exploration",
    "answer",
    "llm_match",
    "llm_match_extra",
    "threedmem_prefilter",
    "threedmem_choose",
}


def test_every_expected_prompt_is_a_file() -> None:
    assert set(list_prompts()) == EXPECTED
    assert {p.stem for p in PROMPTS_DIR.glob("*.md")} == EXPECTED


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_prompt_loads_with_a_header_that_documents_it(name: str) -> None:
    prompt = load_prompt(name)
    raw = (PROMPTS_DIR / f"{name}.md").read_bytes()
    assert prompt.name == name
    assert prompt.sha256 == hashlib.sha256(raw).hexdigest()
    assert raw.decode().lstrip().startswith("<!--")
    assert "<!--" not in prompt.template and "-->" not in prompt.template  # the header is not sent
    assert prompt.header.startswith(f"{name}:")
    assert "Reply" in prompt.header and "JSON" in prompt.header
    for placeholder in prompt.placeholders:  # every placeholder is explained in the header
        assert placeholder in prompt.header, (name, placeholder)
    assert prompt.placeholders  # every prompt takes data


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_rendered_prompt_has_no_braces_left_but_its_json_examples(name: str) -> None:
    prompt = load_prompt(name)
    text = prompt.render(**{p: f"<{p}>" for p in prompt.placeholders})
    for placeholder in prompt.placeholders:
        assert f"<{placeholder}>" in text
    # what remains in braces are JSON examples: each {...} at the end of a line parses as JSON
    examples = [line[line.index("{") :] for line in text.splitlines() if line.rstrip().endswith("}") and "{" in line]
    assert examples, name
    for example in examples:
        json.loads(example)


def test_render_is_strict() -> None:
    prompt = load_prompt("select_rooms")
    values = {"task_kind": "eqa", "task_text": "Is the stove on?", "rooms": "- R1: kitchen", "k": 5}
    assert "Task (eqa): Is the stove on?" in prompt.render(**values)
    with pytest.raises(ConfigError, match=r"missing value\(s\) \['k'\]"):
        prompt.render(**{n: v for n, v in values.items() if n != "k"})
    with pytest.raises(ConfigError, match=r"unknown value\(s\) \['extra'\]"):
        prompt.render(**values, extra=1)


@settings(max_examples=50, deadline=None)
@given(st.text(max_size=40))
def test_values_are_inserted_verbatim(value: str) -> None:
    prompt = parse_prompt("p", "<!-- test -->\nA {a} and {b}; literal {{braces}}.")
    assert prompt.render(a=value, b=7) == f"A {value} and 7; literal {{braces}}."


def test_hash_covers_the_header_and_the_template(tmp_path: Path) -> None:
    first = parse_prompt("p", "<!-- one -->\nHello {name}")
    assert first.sha256 != parse_prompt("p", "<!-- two -->\nHello {name}").sha256
    assert first.sha256 != parse_prompt("p", "<!-- one -->\nHi {name}").sha256
    assert first.sha256 == parse_prompt("q", "<!-- one -->\nHello {name}").sha256
    assert first.template == "Hello {name}" and first.header == "one"


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("Hello {name}", "header"),
        ("<!-- h -->\n   ", "no text"),
        ("<!-- h -->\nHello {name.attr}", "not a plain"),
        ("<!-- h -->\nHello {name!r}", "not a plain"),
        ("<!-- h -->\nHello {name:>4}", "not a plain"),
        ("<!-- h -->\nHello {0}", "not a plain"),
        ("<!-- h -->\nHello {}", "not a plain"),
        ("<!-- h -->\nHello {name", "literal braces"),
        ('<!-- h -->\nReply {"a": 1}', "not a plain"),
    ],
)
def test_malformed_prompts_are_format_errors(content: str, message: str) -> None:
    with pytest.raises(FormatError, match=message):
        parse_prompt("p", content)


def test_load_from_another_folder(tmp_path: Path) -> None:
    (tmp_path / "greet.md").write_text("<!-- greets -->\nHello {name}!", encoding="utf-8")
    (tmp_path / "notes.txt").write_text("not a prompt", encoding="utf-8")
    assert list_prompts(tmp_path) == ("greet",)
    assert load_prompt("greet", tmp_path).render(name="R3") == "Hello R3!"
    with pytest.raises(ConfigError, match="no prompt 'select_rooms'"):
        load_prompt("select_rooms", tmp_path)
    with pytest.raises(ConfigError, match="not a folder"):
        load_prompt("greet", tmp_path / "missing")


@pytest.mark.parametrize("name", ["../select_rooms", "Select_Rooms", "select-rooms", ""])
def test_bad_prompt_names(name: str) -> None:
    with pytest.raises(ConfigError, match="prompt name"):
        load_prompt(name)
