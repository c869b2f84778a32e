"""``obsgraph export``: a saved scene graph as a file other tools open.

``obsgraph export GRAPH_DIR --format networkx --out graph.json`` writes the node-link JSON of
:func:`~obsgraph.graph.export.node_link_data` (open it with
``networkx.node_link_graph(json.load(f), edges="edges")``); ``--format spark-dsg --out
graph.sparkdsg`` writes the Spark-DSG file of :func:`~obsgraph.graph.export.to_spark_dsg` (open it
with ``spark_dsg.DynamicSceneGraph.load(path)``; ``.json`` and ``.bson`` names are Spark-DSG's
JSON encodings; ``pip install 'obsgraph[export]'``). What each holds: :mod:`obsgraph.graph.export`.

GRAPH_DIR is a folder written by ``obsgraph build`` (or any graph save); a folder that is not one
is a one-line error (status 1). An existing ``--out`` file is replaced only with
``--overwrite``, as ``obsgraph build`` replaces a graph folder; the write is atomic.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from obsgraph.cli.options import add_config_option
from obsgraph.core.errors import FormatError
from obsgraph.graph.export import EXPORT_FORMATS, SPARK_DSG_EXTENSIONS, write_export
from obsgraph.graph.scene_graph import SceneGraph

__all__ = ["register"]

#: How to open each format, printed after the export.
_OPEN_WITH = {
    "networkx": 'networkx.node_link_graph(json.load(open("{out}")), edges="edges")',
    "spark-dsg": 'spark_dsg.DynamicSceneGraph.load("{out}")',
}


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``obsgraph export``."""
    export = subparsers.add_parser(
        "export", help="write a saved scene graph as networkx node-link JSON or a Spark-DSG file"
    )
    export.add_argument("graph", type=Path, metavar="GRAPH_DIR", help="a folder written by obsgraph build")
    export.add_argument(
        "--format",
        choices=EXPORT_FORMATS,
        required=True,
        help="networkx: node-link JSON (any file name); spark-dsg: a Spark-DSG file named "
        f"{', '.join('*' + e for e in SPARK_DSG_EXTENSIONS)} (needs the export extra) "
        "(required, no default)",
    )
    export.add_argument(
        "--out", type=Path, required=True, metavar="FILE", help="the file to write (required, no default)"
    )
    export.add_argument("--overwrite", action="store_true", help="replace an existing --out file (default: refuse to)")
    add_config_option(export)
    export.set_defaults(handler=_cmd_export)


def _cmd_export(args: argparse.Namespace) -> int:
    out: Path = args.out
    if out.is_dir():
        raise FormatError(f"{out} is a folder; --out names the file to write")
    if out.exists() and not args.overwrite:
        raise FormatError(f"{out} already exists; pass --overwrite to replace it")
    graph = SceneGraph.load(args.graph)
    write_export(graph, out, args.format)
    summary = graph.summary()
    print(
        f"exported {summary.rooms} rooms, {summary.views} views and {summary.objects} objects of {args.graph} "
        f"to {out} ({args.format}); open it with {_OPEN_WITH[args.format].format(out=out)}"
    )
    return 0
