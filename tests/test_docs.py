"""The documentation: README.md and docs/*.md.

* every relative Markdown link points to an existing file and every ``#anchor`` to a heading of the
  target page (GitHub's heading slugs);
* the generated blocks (the configuration key table, the command-line reference) equal what their
  generators give now, and ``python -m cgfem.docgen`` rewrites only them (``--check`` names a stale page);
* every ``cgfem ...`` command line shown in a console block parses with the real command line, and
  the ones that name a shipped config or study file pass ``cgfem validate`` / ``cgfem study --dry-run``;
* the README is the front door: at most about 300 lines, its test command is ``make test`` (what CI runs),
  it links every docs page.
"""

from __future__ import annotations

import ast
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from cgfem import docgen
from cgfem_cli.main import cli

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _rel(path: Path) -> str:
    return str(path.relative_to(ROOT))


# ----------------------------------------------------------------------------- Markdown parsing
FENCE = re.compile(r"^\s*(```|~~~)")
HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")
LINK = re.compile(r"(?<!!)\[((?:[^\[\]]|\[[^\]]*\])*)\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
CODE_SPAN = re.compile(r"`[^`]*`")


def _prose_lines(text: str):
    """(line number, line) of the lines outside fenced code blocks."""
    fenced = False
    for n, line in enumerate(text.splitlines(), 1):
        if FENCE.match(line):
            fenced = not fenced
            continue
        if not fenced:
            yield n, line


def _code_blocks(text: str, info: str):
    """The fenced blocks whose info string is `info`, as lists of lines."""
    blocks, current = [], None
    for line in text.splitlines():
        m = FENCE.match(line)
        if m and current is None:
            current = [] if line.strip()[3:].strip() == info else False
        elif m:
            if current:
                blocks.append(current)
            current = None
        elif current is not False and current is not None:
            current.append(line)
    return blocks


def github_slug(heading: str) -> str:
    """The anchor GitHub gives a heading: the rendered text, lower case, punctuation dropped
    (letters, digits, '_' and '-' kept), spaces as '-'."""
    text = LINK.sub(lambda m: m.group(1), heading)
    text = text.replace("`", "")
    text = re.sub(r"(\*\*|__|\*)", "", text)
    text = text.strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(text: str) -> set[str]:
    """Every heading anchor of a page, duplicates numbered as GitHub does (x, x-1, x-2, ...)."""
    seen: dict[str, int] = {}
    out = set()
    for _, line in _prose_lines(text):
        m = HEADING.match(line)
        if not m:
            continue
        slug = github_slug(m.group(2))
        if slug in seen:
            seen[slug] += 1
            out.add(f"{slug}-{seen[slug]}")
        else:
            seen[slug] = 0
            out.add(slug)
    return out


def links(text: str):
    """(line number, target) of every Markdown link outside code blocks and code spans."""
    for n, line in _prose_lines(text):
        for m in LINK.finditer(CODE_SPAN.sub("", line)):
            yield n, m.group(2)


def test_slugs_follow_github():
    assert github_slug("Two discretisations: the 3D reference and the axisymmetric fast path") == \
        "two-discretisations-the-3d-reference-and-the-axisymmetric-fast-path"
    assert github_slug("`power.csv` and the test it assumes") == "powercsv-and-the-test-it-assumes"
    assert github_slug("Glossary: code names ↔ paper") == "glossary-code-names--paper"
    assert github_slug("6. The axisymmetric model (`mesh.kind: axisymmetric`)") == \
        "6-the-axisymmetric-model-meshkind-axisymmetric"
    assert github_slug("cgfem design max-velocity") == "cgfem-design-max-velocity"
    assert anchors("# A\n## A\n```\n# not a heading\n```\n### A\n") == {"a", "a-1", "a-2"}


@pytest.mark.parametrize("page", PAGES, ids=_rel)
def test_every_relative_link_resolves(page):
    text = page.read_text(encoding="utf-8")
    broken = []
    for n, target in links(text):
        if re.match(r"[a-z][a-z0-9+.-]*:", target):          # https:, mailto:: not checked here
            continue
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if not dest.exists():
            broken.append(f"{_rel(page)}:{n}: {target}: no such file")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest.read_text(encoding="utf-8")):
            broken.append(f"{_rel(page)}:{n}: {target}: no heading #{anchor} in {dest.name}")
    assert broken == []


def test_the_link_checker_finds_broken_links(tmp_path):
    (tmp_path / "a.md").write_text("# Top\n## Sub part\n", encoding="utf-8")
    page = tmp_path / "b.md"
    page.write_text("[ok](a.md#sub-part) [bad anchor](a.md#nope) [no file](c.md) `[code](x.md)`\n"
                    "```\n[in a block](y.md)\n```\n", encoding="utf-8")
    found = [t for _, t in links(page.read_text())]
    assert found == ["a.md#sub-part", "a.md#nope", "c.md"]
    assert "sub-part" in anchors((tmp_path / "a.md").read_text()) and "nope" not in anchors(
        (tmp_path / "a.md").read_text())


# ----------------------------------------------------------------------------- generated blocks
@pytest.mark.parametrize("block", docgen.BLOCKS, ids=lambda b: b.name)
def test_generated_blocks_are_up_to_date(block):
    text = (ROOT / block.path).read_text(encoding="utf-8")
    current = docgen.block_text(text, block)
    assert current is not None, f"{block.path} lost its {block.name} markers"
    assert current == block.generate(), f"{block.path}: the {block.name} block is stale: run `make docs`"


def test_docgen_check_names_the_stale_page_and_write_restores_it(tmp_path):
    for block in docgen.BLOCKS:
        (tmp_path / block.path).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / block.path, tmp_path / block.path)
    cli_page = tmp_path / "docs" / "reference-cli.md"
    good = cli_page.read_text(encoding="utf-8")
    assert docgen.main(["--check", "--root", str(tmp_path)]) == 0
    cli_page.write_text(good.replace("| `--overwrite` | flag |", "| `--overwrite` | text |"), encoding="utf-8")
    out = subprocess.run([sys.executable, "-m", "cgfem.docgen", "--check", "--root", str(tmp_path)],
                         cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 1
    assert out.stderr.splitlines() == ["docs/reference-cli.md: generated block is stale; run `make docs`"]
    assert docgen.stale_pages(tmp_path) == [cli_page]
    config_before = (tmp_path / "docs" / "reference-config.md").read_bytes()
    assert docgen.main(["--root", str(tmp_path)]) == 0
    assert cli_page.read_text(encoding="utf-8") == good               # the block again, the rest untouched
    assert (tmp_path / "docs" / "reference-config.md").read_bytes() == config_before
    # text outside the markers is never touched
    cli_page.write_text(good.replace("# Command-line reference", "# Command-line reference (edited)"),
                        encoding="utf-8")
    assert docgen.main(["--root", str(tmp_path)]) == 0
    assert cli_page.read_text(encoding="utf-8").startswith("# Command-line reference (edited)")


def test_docgen_without_markers_is_one_line_exit_2(tmp_path, capsys):
    for block in docgen.BLOCKS:
        (tmp_path / block.path).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / block.path).write_text("# a page without markers\n", encoding="utf-8")
    assert docgen.main(["--root", str(tmp_path)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("error: docs/reference-config.md: no schema-table markers")
    assert (tmp_path / "docs" / "reference-config.md").read_text() == "# a page without markers\n"


def _commands(group: click.Group, ctx: click.Context):
    for name in group.list_commands(ctx):
        cmd = group.get_command(ctx, name)
        sub = click.Context(cmd, info_name=name, parent=ctx)
        yield sub.command_path, cmd
        if isinstance(cmd, click.Group):
            yield from _commands(cmd, sub)


def test_cli_reference_has_every_command_and_option():
    text = docgen.cli_reference()
    sections = re.split(r"^(#{2,4} cgfem.*)$", text, flags=re.M)
    by_path = {sections[i].lstrip("#").strip(): sections[i + 1] for i in range(1, len(sections), 2)}
    commands = list(_commands(cli, click.Context(cli, info_name="cgfem")))
    assert len(commands) >= 13
    assert set(by_path) == {"cgfem", *(path for path, _ in commands)}
    for path, cmd in commands:
        body = by_path[path]
        assert f"Usage: `{path} " in body
        for param in cmd.params:
            if param.param_type_name == "argument":
                assert f"| `{param.human_readable_name}` |" in body, (path, param.name)
            else:
                for opt in param.opts:
                    assert f"`{opt}`" in body, (path, opt)
            if getattr(param, "help", None):
                assert param.help.split()[0] in body, (path, param.name)


def test_docgen_and_schema_table_layering():
    """config writes nothing and imports nothing from io; docgen loads no command module on import."""
    tree = ast.parse((ROOT / "cgfem" / "config" / "schema_table.py").read_text(encoding="utf-8"))
    modules = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    modules |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert {m for m in modules if m and m.startswith("cgfem")} <= {"cgfem.config.schema"}
    calls = {n.func.attr for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute)}
    assert not calls & {"write_text", "write_bytes", "open"}
    out = subprocess.run([sys.executable, "-c", "import sys, cgfem.docgen; "
                          "print(sorted(m for m in sys.modules if m.startswith(('cgfem_cli', 'numpy', 'click'))))"],
                         cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "[]", out.stdout + out.stderr


# ----------------------------------------------------------------------------- command lines shown
def _console_commands():
    """(page, command line as shell words) of every `$ cgfem ...` line of a console block."""
    for page in PAGES:
        for block in _code_blocks(page.read_text(encoding="utf-8"), "console"):
            lines = iter(block)
            for line in lines:
                while line.rstrip().endswith("\\"):
                    line = line.rstrip()[:-1] + " " + next(lines).strip()
                if not line.startswith("$ cgfem "):
                    continue
                words = shlex.split(line[2:], comments=True)
                for stop in (">", "|", "&"):
                    if stop in words:
                        words = words[:words.index(stop)]
                yield page, words


COMMAND_LINES = list(_console_commands())


def test_the_docs_show_command_lines():
    shown = {tuple(w[1:3]) for _, w in COMMAND_LINES}
    for name in ("validate", "run", "postgrow", "plot", "study", "power", "fit"):
        assert any(s[0] == name for s in shown), name
    assert ("design", "min-precompression") in shown and ("design", "max-velocity") in shown


def _with_stand_in_fit(study_file: Path, tmp_path: Path) -> Path:
    """A study file whose `from_fit` folder the page's earlier `cgfem fit` command writes (results/ is
    not in the repository): a copy in tmp_path with a stand-in fit.json (the growth rates at the base
    config's values, SE 10 %), its base path made absolute. Other study files unchanged."""
    import json

    import yaml

    data = yaml.safe_load(study_file.read_text(encoding="utf-8"))
    fits = [e["from_fit"] for e in data.get("vary", []) if isinstance(e, dict) and "from_fit" in e]
    if not fits or (study_file.parent / fits[0] / "fit.json").is_file():
        return study_file
    from cgfem.config import load_config
    from cgfem.config.keys import get

    base = load_config(study_file.parent / data["base"])
    keys = [f"protocol.growth.rates_percent_per_day.{g}.{c}" for g in ("unstimulated", "stimulated") for c in ("pg", "col")]
    est = [float(get(base, k)) for k in keys]
    (tmp_path / "fit").mkdir()
    (tmp_path / "fit" / "fit.json").write_text(json.dumps({
        "parameters": [{"key": k, "initial": e, "estimate": e, "standard_error": 0.1 * e, "identifiable": True}
                       for k, e in zip(keys, est)],
        "correlation": {"keys": keys, "matrix": [[float(i == j) for j in range(4)] for i in range(4)]}}))
    data["base"] = str(study_file.parent / data["base"])
    data["vary"] = [{"from_fit": str(tmp_path / "fit")} if isinstance(e, dict) and "from_fit" in e else e
                    for e in data["vary"]]
    copy = tmp_path / study_file.name
    copy.write_text(yaml.safe_dump(data))
    return copy


@pytest.mark.parametrize("page,words", COMMAND_LINES, ids=[f"{_rel(p)}: {' '.join(w[:3])}" for p, w in COMMAND_LINES])
def test_shown_command_lines_parse_and_validate(page, words, tmp_path, monkeypatch):
    """Each line names real commands and options with valid values; a shipped config with its --set
    overrides passes `cgfem validate`, a shipped study file `cgfem study --dry-run`."""
    monkeypatch.chdir(ROOT)
    monkeypatch.setenv("CGFEM_MEMORY_AVAILABLE", "64GiB")      # the docs' meshes, not this machine
    cmd, args, ctx = cli, list(words[1:]), click.Context(cli, info_name="cgfem")
    while isinstance(cmd, click.Group):
        name = args.pop(0)
        cmd = cmd.get_command(ctx, name)
        assert cmd is not None, f"{_rel(page)}: no command {name!r} in {' '.join(words)}"
        ctx = click.Context(cmd, info_name=name, parent=ctx)
    sub = cmd.make_context(ctx.info_name, list(args), parent=ctx.parent)   # UsageError on a bad option
    params = sub.params
    overrides = list(params.get("overrides", ()))
    runner = CliRunner()
    if "config" in params and (ROOT / params["config"]).is_file():
        from cgfem_cli.design_cmd import is_study_file

        sets = sum((["--set", o] for o in overrides), [])
        if is_study_file(ROOT / params["config"]):      # cgfem design KIND STUDY.yaml --coverage C
            res = runner.invoke(cli, ["study", str(params["config"]), "--dry-run", "--out", str(tmp_path / "s"), *sets])
        else:
            res = runner.invoke(cli, ["validate", str(params["config"]), *sets])
        assert res.exit_code == 0, res.output
    if cmd.name == "fit":
        from cgfem.config.schema_table import schema_rows

        keys = {row[0].strip("`") for row in schema_rows()}
        assert set(params["params"]) <= keys
    if cmd.name == "study" and (ROOT / params["study_file"]).is_file():
        extra = [*sum((["--set", o] for o in overrides), []),
                 *(["--samples", str(params["samples"])] if params.get("samples") else [])]
        study_file = _with_stand_in_fit(ROOT / params["study_file"], tmp_path)
        res = runner.invoke(cli, ["study", str(study_file), "--dry-run", "--out",
                                  str(tmp_path / "study"), *extra])
        assert res.exit_code == 0, res.output
        assert not (tmp_path / "study").exists()


# ----------------------------------------------------------------------------- the README
def test_readme_is_the_front_door():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 300
    console = [line for block in _code_blocks(text, "console") for line in block]
    assert any(re.fullmatch(r"\$ make test(\s+#.*)?", line) for line in console)
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert "make test" in ci
    assert re.search(r"^test:", (ROOT / "Makefile").read_text(encoding="utf-8"), flags=re.M)
    linked = {(ROOT / t.partition("#")[0]).resolve() for _, t in links(text) if not t.startswith("http")}
    for page in (ROOT / "docs").glob("*.md"):
        assert page.resolve() in linked, f"README.md does not link {_rel(page)}"
    for heading in ("## Set-up", "## Quick start", "## Documentation", "## Layout", "## Licence and citation"):
        assert heading in text.splitlines(), heading
