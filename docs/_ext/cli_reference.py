"""``.. segpromp-cli::``: the command-line reference, generated from the argparse parser so it cannot drift."""

from __future__ import annotations

import argparse

from docutils import nodes
from sphinx.util.docutils import SphinxDirective


def _parsers(parser: argparse.ArgumentParser, prefix: str):
    yield prefix, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _parsers(sub, f"{prefix} {name}")


class CliReference(SphinxDirective):
    def run(self):
        from segpromp.cli import build_parser

        out = []
        for name, parser in _parsers(build_parser(), "segpromp"):
            section = nodes.section(ids=[nodes.make_id(name)])
            section += nodes.title(text=name)
            if parser.description:
                section += nodes.paragraph(text=parser.description)
            section += nodes.literal_block(text=parser.format_help())
            out.append(section)
        return out


def setup(app):
    app.add_directive("segpromp-cli", CliReference)
    return {"parallel_read_safe": True}
