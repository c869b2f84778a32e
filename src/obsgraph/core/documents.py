"""File documents derived from record dataclasses: one schema per record (DESIGN §1.1).

A record's dataclass is its schema. As a field of a pydantic model, ``Annotated[Record,
RecordDocument()]`` reads a JSON object holding exactly the record's init fields, each of its
annotated type, and returns the record itself; ``RecordDocument(array=True)`` reads the same
fields as a JSON array in field order. :func:`record_document` and :func:`record_array` write
them. Constraints a file must meet beyond the types go in the annotations (``pydantic.PositiveInt``
is an ``int``) or in the record's ``__post_init__``.

Validation follows the enclosing model's config (``extra="forbid"``, ``strict``), with one rule
of JSON's: a tuple field takes an array. A :class:`~obsgraph.core.errors.FormatError` the
record's constructor raises becomes a validation error at the field, so a reader that reports
pydantic's errors names the file and the field.

>>> import pydantic
>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class Vote:
...     label: str
...     count: pydantic.PositiveInt
>>> class Ballot(pydantic.BaseModel):
...     model_config = pydantic.ConfigDict(extra="forbid")
...     votes: list[Annotated[Vote, RecordDocument(array=True)]]
>>> Ballot.model_validate({"votes": [["sofa", 2]]}).votes
[Vote(label='sofa', count=2)]
>>> record_array(Vote("sofa", 2))
['sofa', 2]
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass
from typing import Annotated, Any

import pydantic
import typing_extensions
from pydantic_core import core_schema

from obsgraph.core.errors import FormatError

__all__ = ["RecordDocument", "record_array", "record_document"]

#: ``TypedDict``'s functional form, called with a field table computed from the record (the
#: type checker accepts only literal tables). Pydantic validates a TypedDict that has no config
#: of its own under the enclosing model's config, which is why the document is one.
_TYPED_DICT: Any = typing_extensions.TypedDict


@dataclass(frozen=True, slots=True)
class RecordDocument:
    """Pydantic metadata: validate a record dataclass's file document into the record (module docstring).

    Attributes:
        array: the document is a JSON array of the fields in order, not a JSON object.
    """

    array: bool = False

    def __get_pydantic_core_schema__(
        self, source: type[Any], handler: pydantic.GetCoreSchemaHandler
    ) -> core_schema.CoreSchema:
        """The schema of ``source``'s document, followed by the construction of the record."""
        if not (isinstance(source, type) and dataclasses.is_dataclass(source)):
            raise TypeError(f"RecordDocument annotates a dataclass, not {source!r}")
        hints = typing.get_type_hints(source, include_extras=True)
        fields = {field.name: _from_json(hints[field.name]) for field in dataclasses.fields(source) if field.init}
        shape: Any
        if self.array:
            shape = _from_json(tuple.__class_getitem__(tuple(fields.values())))
        else:
            shape = _TYPED_DICT(f"{source.__name__}Document", fields)

        def build(values: Any) -> Any:
            try:
                return source(*values) if self.array else source(**values)
            except FormatError as exc:
                raise ValueError(str(exc)) from exc

        return core_schema.no_info_after_validator_function(build, handler.generate_schema(shape))


def _from_json(hint: Any) -> Any:
    """A field's type as read from JSON: a tuple field takes an array even in strict mode."""
    return Annotated[hint, pydantic.Strict(False)] if typing.get_origin(hint) is tuple else hint


def record_document(record: Any) -> dict[str, Any]:
    """The JSON-ready object of a record dataclass: its init fields in order, tuples as lists."""
    return {field.name: _to_json(getattr(record, field.name)) for field in dataclasses.fields(record) if field.init}


def record_array(record: Any) -> list[Any]:
    """The JSON-ready array of a record dataclass: its init fields in order, tuples as lists."""
    return list(record_document(record).values())


def _to_json(value: Any) -> Any:
    return [_to_json(item) for item in value] if isinstance(value, tuple) else value
