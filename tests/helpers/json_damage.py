"""Hypothesis strategies of damaged JSON documents, shared by the fuzz tests of every JSON reader."""

from __future__ import annotations

import json
from typing import Any

from hypothesis import strategies as st

__all__ = ["JSON_VALUES", "damaged"]

#: Any JSON value, small.
JSON_VALUES = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**6), 10**6)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=12),
    lambda children: st.lists(children, max_size=3) | st.dictionaries(st.text(max_size=6), children, max_size=3),
    max_leaves=6,
)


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


def damaged(text: str, values: st.SearchStrategy[Any] = JSON_VALUES) -> st.SearchStrategy[str]:
    """Variants of a JSON document: one value replaced by one of ``values`` (any small JSON value
    by default), a key dropped, the text cut short, or bytes of it changed."""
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
        return text[:index] + args[1] + text[index + 1 :]

    return st.one_of(
        st.tuples(st.integers(0, 10**6), values).map(replace_value),
        st.integers(0, 10**6).map(drop_key),
        st.integers(0, 10**6).map(cut),
        st.tuples(st.integers(0, 10**6), st.sampled_from(list('{}[]",:0-e.\\ \x00n'))).map(flip),
    )
