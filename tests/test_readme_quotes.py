"""The README's quoted tables equal the committed ones (`marl-arm readme`, `bench/readme.py`)."""
from __future__ import annotations

import os

import pytest

from marl_arm.bench.readme import first_table, quotes, render, sync, sync_readme
from marl_arm.cli import main as cli_main

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TABLE = """# A study

`marl-arm bench study` ...

| row | success | steps | seeds |
|---|---|---|---|
| dqn | 0.97 [0.95, 0.99] | 9.4 | 5 |
| random | 0.04 [0.02, 0.10] | 41.0 | 100 episodes |

| a second table | is not quoted |
|---|---|

Verdicts (computed from the runs, `marl_arm/bench/verdicts.py`):

- **claim** (dqn better than random on success): **holds at 5 vs 5 seeds**. P(better) = 1.00.
- **other claim**: no verdict, rows ['vdn'] not run

A note after them.
"""


def _repo(tmp_path, readme: str):
    (tmp_path / "results" / "study").mkdir(parents=True)
    (tmp_path / "results" / "study" / "table.md").write_text(TABLE)
    (tmp_path / "README.md").write_text(readme)
    return tmp_path


def test_the_first_table_is_read_and_cut_to_the_named_columns():
    rows = first_table(TABLE)
    assert rows[0] == ["row", "success", "steps", "seeds"] and len(rows) == 3
    assert render(rows, ["row", "seeds"]) == ("| row | seeds |\n|---|---|\n| dqn | 5 |\n"
                                              "| random | 100 episodes |\n")
    with pytest.raises(ValueError, match=r"columns \['frames'\] are not in the table"):
        render(rows, ["row", "frames"])


def test_a_stale_quote_is_rewritten_from_its_file_and_the_rest_is_kept(tmp_path):
    readme = ("Intro.\n\n<!-- quote: results/study/table.md; row; success -->\n"
              "| row | success |\n|---|---|\n| dqn | 0.50 [0.40, 0.60] |\n<!-- /quote -->\n\n"
              "Outro with | a pipe.\n")
    text, changed = sync(readme, str(_repo(tmp_path, readme)))
    assert changed == ["results/study/table.md; row; success"]
    assert text == ("Intro.\n\n<!-- quote: results/study/table.md; row; success -->\n"
                    "| row | success |\n|---|---|\n| dqn | 0.97 [0.95, 0.99] |\n"
                    "| random | 0.04 [0.02, 0.10] |\n<!-- /quote -->\n\nOutro with | a pipe.\n")
    assert sync(text, str(tmp_path)) == (text, [])


def test_readme_check_names_the_differing_quote_and_fails_while_writing_nothing(tmp_path,
                                                                               capsys):
    readme = "<!-- quote: results/study/table.md -->\n| row |\n|---|\n<!-- /quote -->\n"
    root = _repo(tmp_path, readme)
    with pytest.raises(SystemExit) as exit_info:
        cli_main(["readme", "--check", "--root", str(root)])
    assert exit_info.value.code == 1
    assert "differs: results/study/table.md" in capsys.readouterr().out
    assert (root / "README.md").read_text() == readme
    cli_main(["readme", "--root", str(root)])
    assert "| dqn | 0.97 [0.95, 0.99] | 9.4 | 5 |" in (root / "README.md").read_text()
    assert sync_readme(str(root), check=True) == []


@pytest.mark.parametrize("readme, line", [
    ("<!-- quote: results/study/table.md -->\n| old |\n\nProse to keep.\n", 1),
    ("<!-- quote: results/study/table.md -->\nProse to keep.\n"
     "<!-- quote: results/study/table.md -->\n| old |\n<!-- /quote -->\n", 1),
    ("Prose.\n<!-- /quote -->\n", 2)])
def test_a_quote_left_open_is_refused_by_its_line_and_swallows_no_prose(tmp_path, readme, line):
    with pytest.raises(ValueError, match=f"README.md line {line}: "):
        sync(readme, str(_repo(tmp_path, readme)))


def test_a_quote_of_a_missing_file_is_refused_by_name(tmp_path):
    readme = "<!-- quote: results/none/table.md -->\n<!-- /quote -->\n"
    with pytest.raises(ValueError, match="quotes results/none/table.md, which does not exist"):
        sync(readme, str(_repo(tmp_path, readme)))


def test_the_committed_readme_quotes_every_table_as_committed():
    """The drift guard: a redrawn table must be requoted (`marl-arm readme`) before it lands,
    and the README's copies of the studies' tables are quotes (a lost marker fails here)."""
    assert sync_readme(REPO, check=True) == []
    readme = open(os.path.join(REPO, "README.md")).read()
    quoted_files = {spec.split("; ")[0] for _, _, spec in quotes(readme)}
    assert {f"results/{study}/table.md" for study in (
        "action-space", "replay", "headline", "pixel-recipe", "pixels",
        "demo/action-space")} <= quoted_files
    summary = [spec.split(" + ") for _, _, spec in quotes(readme) if " + " in spec]
    assert len(summary) == 1 and {f"results/{study}/table.md#verdicts" for study in (
        "depth", "action-space", "replay", "joints", "pixel-recipe", "pixels")} <= set(summary[0])


def test_a_verdicts_quote_is_the_harness_lines_word_for_word(tmp_path):
    readme = ("Findings:\n<!-- quote: results/study/table.md#verdicts -->\n- **claim**: reversed"
              "\n<!-- /quote -->\nThe prose that reads them.\n")
    text, changed = sync(readme, str(_repo(tmp_path, readme)))
    assert changed == ["results/study/table.md#verdicts"]
    assert text == ("Findings:\n<!-- quote: results/study/table.md#verdicts -->\n"
                    "- **claim** (dqn better than random on success): **holds at 5 vs 5 seeds**. "
                    "P(better) = 1.00.\n- **other claim**: no verdict, rows ['vdn'] not run\n"
                    "<!-- /quote -->\nThe prose that reads them.\n")
    (tmp_path / "results" / "study" / "table.md").write_text(TABLE.split("Verdicts")[0])
    with pytest.raises(ValueError, match="quotes the verdicts of results/study/table.md, "
                                         "which has none"):
        sync(readme, str(tmp_path))


def test_verdicts_quotes_joined_are_one_table_of_every_verdict_beside_its_study(tmp_path):
    """Two studies' verdicts joined by " + ": one row a verdict, in the quote's order, with its
    study, whether that table is current, the verdict and its numbers ("–" without one); a
    join of anything but verdicts is refused."""
    _repo(tmp_path, "")
    (tmp_path / "results" / "other").mkdir()
    (tmp_path / "results" / "other" / "table.md").write_text(
        "# Other\n\n**Stale** (as of ...)\n\nVerdicts (computed from the runs, ...):\n\n"
        "- **Table 3, replay** (replay better than no replay on success): **reversed at 5 vs 5 "
        "seeds**. P(better) = 0.08 [0.00, 0.30], permutation p = 0.032; IQM of replay minus no "
        "replay -0.04 [-0.05, -0.01].\n- none: no compared row was run\n")
    spec = "results/other/table.md#verdicts + results/study/table.md#verdicts"
    readme = f"<!-- quote: {spec} -->\n<!-- /quote -->\n"
    text, changed = sync(readme, str(tmp_path))
    assert changed == [spec]
    assert text.split("\n")[1:7] == [
        "| study | table | finding | claim | verdict | P(better) [95% CI] | permutation p |",
        "|---|---|---|---|---|---|---|",
        "| `other` | stale | Table 3, replay | replay better than no replay on success | "
        "reversed at 5 vs 5 seeds | 0.08 [0.00, 0.30] | 0.032 |",
        "| `other` | stale | – | – | none: no compared row was run | – | – |",
        "| `study` | – | claim | dqn better than random on success | holds at 5 vs 5 seeds. "
        "P(better) = 1.00 | – | – |",
        "| `study` | – | other claim | – | no verdict, rows ['vdn'] not run | – | – |"]
    with pytest.raises(ValueError, match="only verdicts quotes"):
        sync("<!-- quote: results/study/table.md + results/other/table.md#verdicts -->\n"
             "<!-- /quote -->\n", str(tmp_path))
