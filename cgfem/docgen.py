"""The generated blocks of the documentation: the configuration key table and the command-line reference.

``python -m cgfem.docgen`` (``make docs``) rewrites, in each page of ``BLOCKS``, the text between the
block's begin and end markers with what its generator gives now; the rest of the page is left as it
is. ``python -m cgfem.docgen --check`` writes nothing and exits 1 with one line naming the first stale
page. tests/test_docs.py fails when a block and its generator drift apart.

The generators are pure functions returning Markdown: ``schema_reference()`` (the table of
``cgfem.config.schema_table``) and ``cli_reference()`` (every command of ``cgfem_cli.main:cli``
with its usage line, help text, arguments and options, read from the click objects; the click
group is imported inside the function, so importing this module loads no command module).
"""

from __future__ import annotations

import argparse
import inspect
import re
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

__all__ = ["BLOCKS", "Block", "block_text", "cli_reference", "main", "replace_block", "schema_reference",
           "stale_pages", "write_pages"]

ROOT = Path(__file__).resolve().parents[1]


def schema_reference() -> str:
    """The configuration key table (one row per dotted key), newline-terminated."""
    from cgfem.config.schema_table import schema_table

    return schema_table()


# ----------------------------------------------------------------------------- command line
_CODE_SPAN = re.compile(r"(`[^`]*`)")
_ESCAPE = re.compile(r"([\\*<>|])")
_EDGE_UNDERSCORE = re.compile(r"(?<![0-9A-Za-z])_|_(?![0-9A-Za-z])")


def _md(text: str) -> str:
    """Plain help text as Markdown: characters Markdown would read as markup are escaped outside
    code spans; a ``|`` is escaped inside code spans too, so that the text can sit in a table cell."""
    parts = []
    for i, part in enumerate(_CODE_SPAN.split(text)):
        if i % 2:
            parts.append(part.replace("|", "\\|"))
        else:
            part = _ESCAPE.sub(r"\\\1", part)
            parts.append(_EDGE_UNDERSCORE.sub(r"\\_", part))
    return "".join(parts)


def _help_paragraphs(text: str | None) -> list[str]:
    """Click help text as Markdown paragraphs: text after a form feed is hidden from the help, as
    click does; a paragraph opened by a ``\\b`` line keeps its line breaks (a text block)."""
    text = inspect.cleandoc(text or "").split("\f", 1)[0].strip()
    out = []
    for para in re.split(r"\n\s*\n", text):
        lines = para.splitlines()
        if not lines:
            continue
        if lines[0].strip() == "\b":
            out.append("```text\n" + "\n".join(lines[1:]) + "\n```")
        else:
            out.append(_md(" ".join(line.strip() for line in lines)))
    return out


def _bounds(info: dict) -> str:
    out = []
    if info.get("min") is not None:
        out.append(f"{'>' if info.get('min_open') else '>='} {info['min']:g}")
    if info.get("max") is not None:
        out.append(f"{'<' if info.get('max_open') else '<='} {info['max']:g}")
    return ", ".join(out)


def _type_text(param) -> str:
    """What a parameter takes: flag, file, folder, integer >= 1, a choice, ... (repeatable)."""
    if getattr(param, "is_flag", False):
        return "flag"
    info = param.type.to_info_dict()
    kind = info.get("param_type")
    if kind == "Path":
        text = ("file" if not info.get("dir_okay") else
                "folder" if not info.get("file_okay") else "path")
    elif kind == "Choice":
        text = " \\| ".join(f"`{c}`" for c in info["choices"])
    elif kind in ("IntRange", "FloatRange"):
        text = ("integer" if kind == "IntRange" else "number") + f" {_bounds(info)}"
    else:
        text = {"Int": "integer", "Float": "number", "String": "text", "Bool": "true or false"}.get(
            kind, str(info.get("name", kind)))
    if param.metavar:
        text += f" `{param.metavar}`"
    if param.multiple:
        text += ", repeatable"
    return text


def _default_text(param) -> str:
    if param.required:
        return "required"
    if param.param_type_name == "argument":
        return "optional"
    if getattr(param, "is_flag", False):
        return "off"
    default = param.to_info_dict().get("default")
    if default is None or default == () or default == []:
        return ""
    if isinstance(default, float):
        return f"`{default:g}`"
    return f"`{default}`"


def _param_name(param) -> str:
    if param.param_type_name == "argument":
        return f"`{param.human_readable_name}`"
    return ", ".join(f"`{opt}`" for opt in [*param.opts, *param.secondary_opts])


def _context(cmd, name: str, parent=None):
    import click

    return click.Context(cmd, info_name=name, parent=parent, **cmd.context_settings)


def _command_section(cmd, ctx, depth: int, note: str = "") -> list[str]:
    import click

    usage = " ".join([ctx.command_path, *cmd.collect_usage_pieces(ctx)])
    lines = [f"{'#' * depth} {ctx.command_path}", "", f"Usage: `{usage}`", ""]
    for para in [*_help_paragraphs(cmd.help), *([note] if note else [])]:
        lines += [para, ""]
    params = [p for p in cmd.params if not getattr(p, "hidden", False)]
    if params:
        lines += ["| argument or option | takes | default | meaning |", "| --- | --- | --- | --- |"]
        for p in params:
            meaning = " ".join(_help_paragraphs(getattr(p, "help", None)))
            lines.append(f"| {_param_name(p)} | {_type_text(p)} | {_default_text(p)} | {meaning} |")
        lines.append("")
    if isinstance(cmd, click.Group):
        names = [n for n in cmd.list_commands(ctx) if not cmd.get_command(ctx, n).hidden]
        lines += [("Commands: " if depth == 2 else "Subcommands: ")
                  + ", ".join(f"`{n}`" for n in names) + ".", ""]
        for name in names:
            sub = cmd.get_command(ctx, name)
            lines += _command_section(sub, _context(sub, name, ctx), depth + 1)
    return lines


def cli_reference() -> str:
    """Every command of the ``cgfem`` command line, from the click objects, newline-terminated."""
    from cgfem_cli.main import cli

    ctx = _context(cli, "cgfem")
    names = " and ".join(f"`{n}`" for n in ctx.help_option_names)
    lines = _command_section(cli, ctx, 2, f"Every command takes {names}: print its help and exit.")
    return "\n".join(lines).rstrip("\n") + "\n"


# ----------------------------------------------------------------------------- blocks and pages
@dataclass(frozen=True)
class Block:
    """A generated block of a documentation page (path relative to the repository root)."""

    path: str
    name: str
    source: str
    generate: Callable[[], str]

    @property
    def begin(self) -> str:
        return f"<!-- generated: {self.name} (from {self.source} by `make docs`; do not edit) -->"

    @property
    def end(self) -> str:
        return f"<!-- end generated: {self.name} -->"


BLOCKS = (
    Block("docs/reference-config.md", "schema-table", "cgfem/config/schema.py", schema_reference),
    Block("docs/reference-cli.md", "cli-reference", "the click commands of cgfem_cli", cli_reference),
)


class DocgenError(Exception):
    """A page or its markers are missing (one line naming the page)."""


def block_text(text: str, block: Block) -> str | None:
    """The text between the block's markers in `text` (None if either marker is missing)."""
    if block.begin not in text or block.end not in text.split(block.begin, 1)[1]:
        return None
    return text.split(block.begin, 1)[1].split(block.end, 1)[0].strip("\n") + "\n"


def replace_block(text: str, block: Block, content: str, where: str = "page") -> str:
    """`text` with the block's content replaced by `content`."""
    if block_text(text, block) is None:
        raise DocgenError(f"{where}: no {block.name} markers (expected {block.begin!r} ... {block.end!r})")
    head, rest = text.split(block.begin, 1)
    tail = rest.split(block.end, 1)[1]
    return f"{head}{block.begin}\n{content}{block.end}{tail}"


def _rendered(root: Path) -> dict[Path, tuple[str, str]]:
    """{page: (text now, text with every block regenerated)}."""
    pages: dict[Path, tuple[str, str]] = {}
    for block in BLOCKS:
        path = root / block.path
        if path not in pages:
            if not path.is_file():
                raise DocgenError(f"{block.path}: no such file (run from the repository root or pass --root)")
            text = path.read_text(encoding="utf-8")
            pages[path] = (text, text)
        old, new = pages[path]
        pages[path] = (old, replace_block(new, block, block.generate(), block.path))
    return pages


def stale_pages(root: Path = ROOT) -> list[Path]:
    """Pages whose generated blocks differ from what the generators give now."""
    return [path for path, (old, new) in _rendered(root).items() if old != new]


def write_pages(root: Path = ROOT) -> list[tuple[Path, bool]]:
    """Regenerate every block; [(page, changed)]. Pages are written atomically, and only if changed."""
    from cgfem.io.atomic import atomic_write_text

    out = []
    for path, (old, new) in _rendered(root).items():
        if new != old:
            atomic_write_text(path, new)
        out.append((path, new != old))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m cgfem.docgen", description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 if a generated block is stale")
    parser.add_argument("--root", type=Path, default=ROOT, help="repository root [default: %(default)s]")
    args = parser.parse_args(argv)
    try:
        if args.check:
            stale = stale_pages(args.root)
            if stale:
                rel = stale[0].relative_to(args.root) if stale[0].is_relative_to(args.root) else stale[0]
                print(f"{rel}: generated block is stale; run `make docs`", file=sys.stderr)
                return 1
            print("generated documentation blocks are up to date")
            return 0
        for path, changed in write_pages(args.root):
            rel = path.relative_to(args.root) if path.is_relative_to(args.root) else path
            print(f"{rel}: {'rewritten' if changed else 'up to date'}")
        return 0
    except DocgenError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
