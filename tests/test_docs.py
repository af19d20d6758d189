"""The documents' lists of methods, channel models, launchers and config groups are the code's: every `config/`
block of README.md and docs/ is what `python -m ristool.config.docs` writes from the method table, conf/ and the
schemas, and the prose that describes each method and channel model names every one of them."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ristool.cli import app
from ristool.config import docs
from ristool.config import schema as s
from ristool.config.keys import Method
from ristool.errors import RistoolError
from ristool.tables import fill_text, marker

ROOT = Path(__file__).resolve().parents[1]
REGENERATE = "regenerate the documents' lists with: python -m ristool.config.docs"


def block(document: str, name: str) -> str:
    """The text of the block config/NAME in `document`, read with a pattern of this test's own."""
    text = (ROOT / document).read_text()
    found = re.findall(rf"<!-- begin generated: config/{re.escape(name)} -->(.*?)<!-- end generated: ", text, re.S)
    assert len(found) == 1, f"{document}: one block config/{name} expected, found {len(found)}"
    return found[0]


def names_in(text: str) -> list[str]:
    """The names in backticks of a list such as "`fig2` (default), `fig3`"."""
    return re.findall(r"`([^`]+)`", text)


def stems(group: str) -> set[str]:
    return {path.stem for path in (ROOT / "conf" / group).glob("*.yaml")}


def test_every_documents_lists_are_what_the_code_gives():
    assert docs.stale() == [], REGENERATE


def test_a_method_added_to_the_table_makes_the_documents_stale_until_regenerated(tmp_path, monkeypatch):
    """Adding a method needs no edit of the documents: the test above fails until the one command has run."""
    for document in docs.documents():
        (tmp_path / document).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / document, tmp_path / document)
    docs.write(tmp_path)  # copies up to date with the code as it stands
    assert docs.stale(tmp_path) == []
    mine = Method(s.ZfConfig, "ristool.methods.mine.solve_mine", "my own phases, then ZF", "Mine")
    monkeypatch.setattr(s, "BUILTIN_METHODS", {**s.BUILTIN_METHODS, "mine": mine})
    assert docs.stale(tmp_path) == ["README.md", "docs/architecture.md"]
    assert docs.write(tmp_path) == ["README.md", "docs/architecture.md"]
    assert docs.stale(tmp_path) == []
    readme = (tmp_path / "README.md").read_text()
    assert "| `mine` | my own phases, then ZF | Mine |  |" in readme
    assert ", `mine`<!-- end generated: config/method-names -->" in readme
    assert ", `mine` (`mine.py`)<!-- end generated: " in (tmp_path / "docs/architecture.md").read_text()


def test_the_lists_name_what_conf_and_the_command_line_hold():
    """Each list against a source of its own: the files of conf/ and `ristool evaluate --help`."""
    methods = names_in(block("README.md", "method-names"))
    assert set(methods) == stems("method"), REGENERATE
    assert names_in(block("README.md", "options/method")) == methods
    shown = " ".join(CliRunner().invoke(app, ["evaluate", "--help"], terminal_width=200).output.split())
    assert f"method={'|'.join(methods)}" in shown  # the help's order, the figures' order
    table = block("README.md", "methods")
    assert [line.split("|")[1].strip().strip("`") for line in table.strip().splitlines()[2:]] == methods
    assert "| `es` | evolution strategies on the phases, from rewards | ES | yes |" in table
    for group in ("system", "scenario", "channel", "profile"):
        assert set(names_in(block("README.md", f"options/{group}"))) == stems(group), group
    default = re.findall(r"- (\w+): (\w+)", (ROOT / "conf" / "config.yaml").read_text())
    for group, option in default:
        assert f"`{option}` (default)" in block("README.md", f"options/{group}"), group
    assert set(names_in(block("README.md", "launcher-names"))) == stems("launcher")
    rows = block("README.md", "launchers").strip().splitlines()[2:]
    assert [names_in(row.split("|")[1])[0] for row in rows] == ["joblib", "basic", "submitit_local", "slurm"]
    assert "`joblib` (default)" in rows[0] and rows[1].endswith("| none |")
    bases = names_in(block("README.md", "bases"))
    for path in (ROOT / "conf").glob("*/*.yaml"):
        first = re.search(r"defaults:\s*\n\s*- (base_\w+)", path.read_text())
        assert first is None or first.group(1) in bases, path
    assert "base_es" in bases and "base_multiray" in bases
    assert names_in(block("README.md", "learners")) == ["ddpg", "ddpg_hybrid", "es", "unfolded"]
    assert "`channel.scatter_margin_m`, `channel.wavefront` (multiray)" in block("README.md", "channel-keys")


def test_the_prose_describes_every_method_and_channel_model():
    """The descriptions cannot be generated; each must still name every method and model the code has."""
    readme = (ROOT / "README.md").read_text()
    features = readme.split("- **Beamformer back ends on identical channels:**")[1].split("\n- **")[0]
    described = re.findall(r"^  - `(\w+)`:", features, re.MULTILINE)
    missing = [name for name in s.BUILTIN_METHODS if name not in described]
    assert not missing, f"README.md's list of back ends does not describe {missing}"
    channels = readme.split("- **THz channels that follow the paper's system model:**")[1].split("\n- **")[0]
    model = (ROOT / "docs" / "model.md").read_text()
    rows = model.split("## Small-scale fading (`channel=`)")[1].split("\n## ")[0]
    for option in s.GROUP_OPTION_SCHEMAS["channel"]:
        assert f"`{option}`" in channels, f"README.md's channel models do not name {option}"
        assert re.search(rf"^\| `{option}`", rows, re.MULTILINE), f"docs/model.md's channel table lacks {option}"
    for name in s.BUILTIN_METHODS:
        assert f"`method={name}`" in model, f"docs/model.md does not describe method={name}"


@pytest.mark.parametrize(
    ("text", "what"),
    [
        ("a <!-- begin generated: config/nope -->x<!-- end generated: config/nope -->\n", "no list config/nope"),
        ("<!-- begin generated: config/method-names -->x<!-- end generated: config/method-names -->\n", "inline"),
        ("a <!-- begin generated: config/method-names -->x\n", "config/method-names is not closed"),
    ],
)
def test_a_malformed_block_is_one_line_naming_the_document(text, what):
    with pytest.raises(RistoolError, match=re.escape(what)) as error:
        docs.generated(text, "doc.md")
    assert str(error.value).startswith("doc.md: ") and "\n" not in str(error.value)


def test_fill_text_fills_a_block_on_its_lines_indented_and_an_inline_one_in_its_line():
    begin, end = marker("f/t")
    listed = f"- item:\n\n  {begin}\n  | old |\n  {end}\n\nafter\n"
    assert (
        fill_text(listed, "f/t", "| a |\n\n| b |\n") == f"- item:\n\n  {begin}\n  | a |\n\n  | b |\n  {end}\n\nafter\n"
    )
    inline = f"| key | see {begin}old{end}, and {begin}{end}. |\n"
    assert fill_text(inline, "f/t", "`x`") == f"| key | see {begin}`x`{end}, and {begin}`x`{end}. |\n"
