"""The README's quoted tables, kept equal to the committed ones (`marl-arm readme`).

A quoted table is a block of the README between two comment lines:

    <!-- quote: results/action-space/table.md -->
    | row | ... |
    <!-- /quote -->

and it is the first markdown table of that file, all of its rows; a quote that names columns
(`<!-- quote: results/headline/table.md; row; success, cube; seeds -->`, separated by "; ")
keeps those, in that order. `sync` rewrites every block from the files; `marl-arm readme --check`
says which blocks differ without writing, so a redrawn table cannot leave the README quoting
its old numbers.
"""
from __future__ import annotations

import os
import re

from marl_arm.atomic import write_text_atomic

QUOTE = re.compile(r"^<!-- quote: (?P<spec>.+?) -->\n(?P<body>.*?)^<!-- /quote -->$",
                   re.MULTILINE | re.DOTALL)


def first_table(markdown: str) -> list[list[str]]:
    """The cells of the first markdown table in `markdown`, row by row (the header first, the
    `|---|` rule left out)."""
    rows, started = [], False
    for line in markdown.splitlines():
        if line.startswith("|"):
            started = True
            cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
            if not all(set(cell) <= {"-", ":"} and cell for cell in cells):
                rows.append(cells)
        elif started:
            break
    return rows


def render(rows: list[list[str]], columns: list[str] | None = None) -> str:
    """`rows` (header first) as a markdown table, cut to `columns` (header names, in the order
    given; all when None)."""
    header = rows[0]
    if columns:
        missing = [name for name in columns if name not in header]
        if missing:
            raise ValueError(f"columns {missing} are not in the table, whose columns are "
                             f"{header}")
        keep = [header.index(name) for name in columns]
        rows = [[row[i] for i in keep] for row in rows]
    lines = ["| " + " | ".join(row) + " |" for row in rows]
    lines.insert(1, "|" + "---|" * len(rows[0]))
    return "\n".join(lines) + "\n"


def quoted(spec: str, root: str) -> str:
    """The block a quote's `spec` ("results/<study>/table.md[; column...]") stands for, read
    from under `root`."""
    path, *columns = [part.strip() for part in spec.split("; ")]
    full = os.path.join(root, path)
    if not os.path.isfile(full):
        raise ValueError(f"the README quotes {path}, which does not exist")
    with open(full) as stream:
        rows = first_table(stream.read())
    if not rows:
        raise ValueError(f"the README quotes {path}, which holds no table")
    return render(rows, columns or None)


def sync(readme: str, root: str) -> tuple[str, list[str]]:
    """`readme` with every quoted block rewritten from the files under `root`, and the specs of
    the blocks that changed."""
    changed = []

    def rewrite(match: re.Match) -> str:
        body = quoted(match["spec"], root)
        if body != match["body"]:
            changed.append(match["spec"])
        return f"<!-- quote: {match['spec']} -->\n{body}<!-- /quote -->"

    return QUOTE.sub(rewrite, readme), changed


def sync_readme(root: str, check: bool = False) -> list[str]:
    """Rewrite `root`'s README.md from its results (not with `check`); returns the specs of the
    blocks that differed."""
    path = os.path.join(root, "README.md")
    with open(path) as stream:
        text, changed = sync(stream.read(), root)
    if changed and not check:
        write_text_atomic(path, text)
    return changed
