"""The README's quoted tables, kept equal to the committed ones (`marl-arm readme`).

A quoted table is a block of the README between two comment lines:

    <!-- quote: results/action-space/table.md -->
    | row | ... |
    <!-- /quote -->

and it is the first markdown table of that file, all of its rows; a quote that names columns
(`<!-- quote: results/headline/table.md; row; success, cube; seeds -->`, separated by "; ")
keeps those, in that order. A quote of `results/<study>/table.md#verdicts` is the list of
verdict lines the harness computed under the table (`bench/verdicts.py`), word for word, so
the README states a finding as the data decided it; a quote of several, joined by " + "
(`<!-- quote: results/depth/table.md#verdicts + results/replay/table.md#verdicts -->`), is one
table of all their verdicts (`verdict_summary`), each beside its study and whether that study's
table is current. `sync` rewrites every block from the
files; `marl-arm readme --check` says which blocks differ without writing, so a redrawn table
cannot leave the README quoting its old numbers or verdicts.
"""
from __future__ import annotations

import os
import re

from marl_arm.atomic import write_text_atomic

OPENER = re.compile(r"<!-- quote: (?P<spec>[^\n]+?) -->")
CLOSER = "<!-- /quote -->"


def first_table(markdown: str) -> list[list[str]]:
    """The cells of the first markdown table in `markdown`, row by row (the header first, the
    `|---|` rule left out)."""
    rows, started = [], False
    for line in markdown.splitlines():
        if line.startswith("|"):
            started = True
            # the tables the harness writes have no empty or escaped (\\|) cells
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


VERDICTS = "#verdicts"  # a quote's path suffix: the verdict lines, not the table
VERDICTS_HEADING = "Verdicts (computed from the runs"  # how the tables introduce them


def verdict_lines(markdown: str) -> list[str]:
    """The bullet lines of the verdicts section of a study's table.md (empty if none)."""
    lines = markdown.splitlines()
    start = next((i for i, line in enumerate(lines) if line.startswith(VERDICTS_HEADING)), None)
    if start is None:
        return []
    bullets = []
    for line in lines[start + 1:]:
        if line.startswith("- "):
            bullets.append(line)
        elif bullets or line.strip():
            break
    return bullets


VERDICT_LINE = re.compile(r"- \*\*(?P<finding>.+?)\*\*(?: \((?P<claim>.+?)\))?: (?P<rest>.+)")
JUDGED = re.compile(r"\*\*(?P<verdict>.+? at \d+ vs \d+ seeds)\*\*\. P\(better\) = "
                    r"(?P<p>\S+ \[\S+, \S+\]), permutation p = (?P<p_value>\d+\.\d+)")
STANDING = re.compile(r"\*\*(Current|Stale)\*\*")  # how a table's header says it


def verdict_summary(paths: list[str], root: str) -> str:
    """The verdicts of the study tables at `paths` (under `root`, in that order) as one table:
    the study, whether its table is current, each finding, its claim, the verdict, P(better)
    with its 95% interval and the permutation test's p ("–" where there is no verdict)."""
    rows = [["study", "table", "finding", "claim", "verdict", "P(better) [95% CI]",
             "permutation p"]]
    for path in paths:
        markdown = _read(path, root)
        standing = STANDING.search(markdown)
        lines = verdict_lines(markdown)
        if not lines:
            raise ValueError(f"the README quotes the verdicts of {path}, which has none")
        for line in lines:
            parsed = VERDICT_LINE.fullmatch(line)
            if parsed is None:  # "- none: no compared row was run" (`verdicts.verdict_note`)
                rows.append([f"`{path.split('/')[-2]}`",
                             standing.group(1).lower() if standing else "–", "–", "–",
                             line.removeprefix("- "), "–", "–"])
                continue
            judged = JUDGED.match(parsed["rest"])
            verdict, p, p_value = (
                (judged["verdict"], judged["p"], judged["p_value"]) if judged
                else (parsed["rest"].replace("**", "").rstrip("."), "–", "–"))
            rows.append([f"`{path.split('/')[-2]}`",
                         standing.group(1).lower() if standing else "–", parsed["finding"],
                         parsed["claim"] or "–", verdict, p, p_value])
    return render(rows)


def _read(path: str, root: str) -> str:
    full = os.path.join(root, path)
    if not os.path.isfile(full):
        raise ValueError(f"the README quotes {path}, which does not exist")
    with open(full) as stream:
        return stream.read()


def quoted(spec: str, root: str) -> str:
    """The block a quote's `spec` ("results/<study>/table.md[; column...]",
    "results/<study>/table.md#verdicts", or several of the latter joined by " + ") stands for,
    read from under `root`."""
    if " + " in spec:
        paths = [part.strip() for part in spec.split(" + ")]
        if not all(path.endswith(VERDICTS) for path in paths):
            raise ValueError(f"the README joins {spec!r} with ' + ': only verdicts quotes "
                             f"(results/<study>/table.md{VERDICTS}) join")
        return verdict_summary([path.removesuffix(VERDICTS) for path in paths], root)
    path, *columns = [part.strip() for part in spec.split("; ")]
    verdicts = path.endswith(VERDICTS)
    path = path.removesuffix(VERDICTS)
    markdown = _read(path, root)
    if verdicts:
        if columns:
            raise ValueError(f"the README quotes {path}{VERDICTS} with columns {columns}: "
                             f"verdicts have none")
        lines = verdict_lines(markdown)
        if not lines:
            raise ValueError(f"the README quotes the verdicts of {path}, which has none")
        return "\n".join(lines) + "\n"
    rows = first_table(markdown)
    if not rows:
        raise ValueError(f"the README quotes {path}, which holds no table")
    if any(len(row) != len(rows[0]) for row in rows):
        raise ValueError(f"the README quotes {path}, whose table has rows of another width "
                         f"than its header")
    try:
        return render(rows, columns or None)
    except ValueError as error:
        raise ValueError(f"the README quotes {path}: {error}") from None


def quotes(readme: str) -> list[tuple[int, int, str]]:
    """(opener line, closer line, spec) of every quote in `readme`, lines counted from 0; a
    quote left open (another opener, or the end, before its closer) is a ValueError naming its
    line."""
    lines, found, start = readme.split("\n"), [], None
    for number, line in enumerate(lines):
        opener = OPENER.fullmatch(line)
        if opener or line == CLOSER:
            if (start is None) == (line == CLOSER):
                at = number if start is None else start
                raise ValueError(f"README.md line {at + 1}: a quote needs one "
                                 f"'<!-- quote: PATH -->' line, then its table, then "
                                 f"'{CLOSER}'")
            if opener:
                start = number
            else:
                found.append((start, number, OPENER.fullmatch(lines[start])["spec"]))
                start = None
    if start is not None:
        raise ValueError(f"README.md line {start + 1}: the quote has no '{CLOSER}' line")
    return found


def sync(readme: str, root: str) -> tuple[str, list[str]]:
    """`readme` with every quoted block rewritten from the files under `root`, and the specs of
    the blocks that changed."""
    lines, changed, done = readme.split("\n"), [], 0
    out = []
    for start, end, spec in quotes(readme):
        body = quoted(spec, root)
        if "\n".join(lines[start + 1:end]) + "\n" != body:
            changed.append(spec)
        out += lines[done:start + 1] + body.rstrip("\n").split("\n")
        done = end
    return "\n".join(out + lines[done:]), changed


def sync_readme(root: str, check: bool = False) -> list[str]:
    """Rewrite `root`'s README.md from its results (not with `check`); returns the specs of the
    blocks that differed."""
    path = os.path.join(root, "README.md")
    if not os.path.isfile(path):
        raise ValueError(f"no README.md in {root}")
    with open(path) as stream:
        text, changed = sync(stream.read(), root)
    if changed and not check:
        write_text_atomic(path, text)
    return changed
