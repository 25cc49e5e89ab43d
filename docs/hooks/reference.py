"""MkDocs hook: the CLI and API reference pages are generated, so they cannot go stale.

- ``<!-- mrta-cli -->`` in a page becomes the reference of every ``mrta``
  command, read from the argparse parser that ``mrta`` itself runs
  (:func:`mrta.cli.build_parser`).
- ``<!-- mrta-api: PACKAGE -->`` becomes one mkdocstrings ``:::`` block per
  public module: for ``mrta``, the package and its plain modules; for a
  subpackage, the subpackage and every module in it.

The build fails when a public module under ``src/mrta`` is on no API page, so
a new module cannot go undocumented.
"""

from __future__ import annotations

import argparse
import ast
import os
import re
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src"
API_MARKER = re.compile(r"<!-- mrta-api: (mrta[\w.]*) -->")
CLI_MARKER = "<!-- mrta-cli -->"


def public_modules() -> list[str]:
    """Every public module under ``src/mrta`` (no ``_private`` part, no ``__main__``)."""
    names = []
    for path in sorted((SRC / "mrta").rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        if any(p.startswith("_") for p in parts):
            continue
        names.append(".".join(parts))
    return names


def is_package(module: str) -> bool:
    """True when ``module`` is a package (a folder with ``__init__.py``)."""
    return (SRC.joinpath(*module.split(".")) / "__init__.py").is_file()


def modules_of(package: str) -> list[str]:
    """The modules an ``<!-- mrta-api: package -->`` marker stands for."""
    out = []
    for name in public_modules():
        if name == package:
            out.append(name)
        elif package == "mrta":
            if name.count(".") == 1 and not is_package(name):
                out.append(name)
        elif name.startswith(package + "."):
            out.append(name)
    return out


def own_names(package: str) -> list[str]:
    """Public names a package's ``__init__.py`` defines itself (not its re-exports)."""
    tree = ast.parse((SRC.joinpath(*package.split(".")) / "__init__.py").read_text("utf-8"))
    names = []
    for node in tree.body:
        if isinstance(node, (ast.ClassDef, ast.FunctionDef)):
            names.append(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names += [t.id for t in targets if isinstance(t, ast.Name)]
    return [n for n in names if not n.startswith("_")]


def api_block(module: str) -> str:
    """One mkdocstrings block; a package shows its docstring and what it defines itself.

    The names a package re-exports are documented in the modules that define
    them, not a second time under the package.
    """
    if not is_package(module):
        return f"::: {module}"
    names = own_names(module)
    members = "[" + ", ".join(names) + "]" if names else "false"
    return f"::: {module}\n    options:\n      members: {members}"


def api_blocks(package: str) -> str:
    """mkdocstrings blocks for the modules of ``package``."""
    modules = modules_of(package)
    if not modules:
        raise ValueError(f"<!-- mrta-api: {package} -->: no such package under src/")
    return "\n\n".join(api_block(m) for m in modules)


def _escape(text: str) -> str:
    return " ".join(text.split()).replace("|", "\\|")


def _argument(action: argparse.Action) -> str:
    if not action.option_strings:
        return f"`{action.metavar or action.dest}`"
    names = ", ".join(action.option_strings)
    if action.nargs == 0:
        return f"`{names}`"
    metavar = action.metavar or action.dest.upper()
    return f"`{names} {metavar}`"


def _meaning(parser: argparse.ArgumentParser, action: argparse.Action) -> str:
    text = ""
    if action.help and action.help != argparse.SUPPRESS:
        text = parser._get_formatter()._expand_help(action)
    if action.choices is not None and not isinstance(action, argparse._SubParsersAction):
        choices = ", ".join(f"`{c}`" for c in action.choices)
        text = f"{text} (one of {choices})" if text else f"one of {choices}"
    if action.required and action.option_strings:
        text = f"**required**; {text}" if text else "**required**"
    return _escape(text) or "-"


def _default(action: argparse.Action) -> str:
    default = action.default
    if default is None or default is argparse.SUPPRESS or action.nargs == 0:
        return ""
    if isinstance(default, (list, tuple)):
        return f"`{','.join(map(str, default))}`" if default else ""
    return f"`{default}`"


def render_parser(
    parser: argparse.ArgumentParser, command: str, summary: str | None, level: int
) -> list[str]:
    """Markdown for ``parser`` and, recursively, its subcommands."""
    lines = [f"{'#' * level} `{command}`", ""]
    if summary:
        lines += [summary[0].upper() + summary[1:] + ".", ""]
    if parser.description and parser.description != summary:
        lines += [" ".join(parser.description.split()), ""]
    lines += ["```text", parser.format_usage().strip(), "```", ""]
    rows = []
    subcommands: list[tuple[str, argparse.ArgumentParser, str | None]] = []
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            for name, sub in action.choices.items():
                subcommands.append((name, sub, helps.get(name)))
            continue
        rows.append(f"| {_argument(action)} | {_meaning(parser, action)} | {_default(action)} |")
    if rows:
        lines += ["| argument | meaning | default |", "|---|---|---|", *rows, ""]
    if subcommands:
        lines += ["| command | what it does |", "|---|---|"]
        for name, _, text in subcommands:
            anchor = f"{command} {name}".replace(" ", "-")
            lines.append(f"| [`{command} {name}`](#{anchor}) | {_escape(text or '')} |")
        lines.append("")
        for name, sub, text in subcommands:
            lines += render_parser(sub, f"{command} {name}", text, min(level + 1, 4))
    return lines


def cli_reference() -> str:
    """The reference of every ``mrta`` command, from the parser ``mrta`` runs."""
    if str(SRC) not in sys.path:
        sys.path.insert(0, str(SRC))
    from mrta.cli import build_parser

    os.environ["COLUMNS"] = "100"  # argparse wraps usage lines to the terminal width
    parser = build_parser()
    lines = render_parser(parser, "mrta", None, 2)
    # the command's own heading is the page title; keep its usage and the command table
    return "\n".join(lines[2:])


def on_pre_build(config: Any) -> None:
    """Fail the build when a public module is on no API page."""
    docs = Path(config["docs_dir"])
    covered: set[str] = set()
    for page in docs.rglob("*.md"):
        for package in API_MARKER.findall(page.read_text(encoding="utf-8")):
            covered.update(modules_of(package))
    missing = [m for m in public_modules() if m not in covered]
    if missing:
        raise SystemExit(
            f"modules on no API page: {', '.join(missing)}; add "
            "'<!-- mrta-api: PACKAGE -->' for their package to a page under docs/api/"
        )


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """Expand the CLI and API markers of a page."""
    if CLI_MARKER in markdown:
        markdown = markdown.replace(CLI_MARKER, cli_reference())
    return API_MARKER.sub(lambda m: api_blocks(m.group(1)), markdown)
