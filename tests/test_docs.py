"""The documentation names only what exists: every relative link and every command shown.

The pages are the README and ``docs/*.md``. On each page:

- a relative Markdown link ``[text](path)`` or ``[text](path#anchor)`` points to an
  existing file or folder (relative to the page), and an anchor into a Markdown page to
  one of its headings (the ids a code host gives them); links with a scheme
  (``https:``, ``mailto:``) are not followed;
- a command shown in a shell code block (```` ```bash ````, or a block without a
  language; ```` ```text ```` blocks hold output and pictures) or in inline code names
  what exists:

  ================================  ==================================================
  command                           checked
  ================================  ==================================================
  ``idobfuzzy SUB [options]``       SUB is in ``scenarios.cli.COMMANDS`` (for
                                    ``scenario NAME``: NAME in ``SCENARIO_NAMES``), and
                                    every option is in the subcommand's ``--help``
  ``python -m MODULE [options]``    the module exists; a module of this project: every
                                    option is in its ``--help``
  ``python FILE.py [options]``      the file exists (relative to the project folder),
                                    and every option is in its ``--help``
  anything else (pip, git, dask)    not checked
  ================================  ==================================================

A word in angle brackets (``<module>``) or in capitals (``NAME``, ``DIR``) is a
placeholder and stands for any value. ``python`` may be ``python3``, ``python3.11`` or
a path such as ``.venv/bin/python``, and ``idobfuzzy`` a path such as
``.venv/bin/idobfuzzy``.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.util
import io
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from scenarios.cli import COMMANDS, SCENARIO_NAMES, main as cli_main

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

#: the two quick-start lines; CI (.ci/run) runs the second verbatim
QUICK_START = [
    'python3 -m venv .venv && .venv/bin/pip install -q -e . && .venv/bin/python -m scenarios.run_all',
    'python3 -m venv .venv && .venv/bin/pip install -q -e ".[test]" && .venv/bin/python -m pytest -q',
]

SHELL_LANGUAGES = {"", "bash", "sh", "shell", "console"}
OPERATORS = {"&&", "||", ";", "|", "&", ">", ">>", "2>", "<", "2>&1"}
PYTHON = re.compile(r"python(3(\.\d+)?)?$")
PLACEHOLDER = re.compile(r"<[^>]*>|^[A-Z][A-Z0-9_]*$")
NUMBER = re.compile(r"-\d*\.?\d+([eE][-+]?\d+)?$")
FENCE = re.compile(r"^\s*(```|~~~)\s*([\w+-]*)")
INLINE_CODE = re.compile(r"(`+)(.+?)\1", re.S)
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
REFERENCE = re.compile(r"^\s*\[[^\]]+\]:\s*(\S+)", re.M)
HEADING = re.compile(r"^(#{1,6})\s+(.+?)\s*#*\s*$")


@dataclass
class Command:
    """One command shown on a page: ``idobfuzzy``, ``python -m`` or ``python FILE``."""
    line: int                     # on the page, from 1
    kind: str                     # "idobfuzzy", "module" or "file"
    target: str                   # the subcommand, the module or the file
    args: list[str] = field(default_factory=list)   # the words after the target

    @property
    def options(self) -> list[str]:
        """The options shown (``--out`` of ``--out=x``), not negative numbers."""
        return [a.split("=", 1)[0] for a in self.args
                if a.startswith("-") and a != "-" and not NUMBER.match(a)]


# -- reading a page ---------------------------------------------------------------------

def split_page(text: str) -> tuple[str, list[tuple[str, int, list[str]]]]:
    """The prose with fenced blocks blanked (offsets kept) and the blocks.

    Returns the prose and, per fenced block, its language, the page line of its first
    content line and its lines.
    """
    lines = text.split("\n")
    prose, blocks, block = [], [], None
    for number, line in enumerate(lines, 1):
        fence = FENCE.match(line)
        if block is None and fence:
            block = (fence.group(2).lower(), number + 1, [], fence.group(1))
            prose.append("")
        elif block is not None and line.strip().startswith(block[3]):
            blocks.append(block[:3])
            block = None
            prose.append("")
        elif block is not None:
            block[2].append(line)
            prose.append("")
        else:
            prose.append(line)
    return "\n".join(prose), blocks


def parse_commands(text: str, line: int) -> list[Command]:
    """The commands in one shell line or inline code span starting on page line ``line``."""
    text = re.sub(r"^\s*\$\s+", "", text.replace("\n", " "))
    try:
        words = shlex.split(text, comments=True)
    except ValueError:                       # an unbalanced quote: read it word by word
        words = text.split()
    segments, current = [], []
    for word in words:
        if word in OPERATORS:
            segments.append(current)
            current = []
        else:
            current.append(word.rstrip(";"))
    segments.append(current)
    found = []
    for words in segments:
        while words and re.match(r"^[A-Z_][A-Z0-9_]*=", words[0]):   # VAR=value command
            words = words[1:]
        if not words:
            continue
        program = Path(words[0]).name
        if program == "idobfuzzy" and len(words) > 1:
            found.append(Command(line, "idobfuzzy", words[1], words[2:]))
        elif PYTHON.match(program) and len(words) > 2 and words[1] == "-m":
            found.append(Command(line, "module", words[2], words[3:]))
        elif PYTHON.match(program) and len(words) > 1 and words[1].endswith(".py"):
            found.append(Command(line, "file", words[1], words[2:]))
    return found


def commands(text: str) -> list[Command]:
    """Every command shown on a page: in shell code blocks and in inline code."""
    prose, blocks = split_page(text)
    found = []
    for language, first, lines in blocks:
        if language in SHELL_LANGUAGES:
            for offset, line in enumerate(lines):
                found += parse_commands(line, first + offset)
    for match in INLINE_CODE.finditer(prose):
        found += parse_commands(match.group(2), prose.count("\n", 0, match.start()) + 1)
    return found


def links(text: str) -> list[tuple[int, str]]:
    """(line, target) of every Markdown link outside code."""
    prose, _ = split_page(text)
    prose = INLINE_CODE.sub(lambda m: "x" * len(m.group(0).replace("\n", "")) +
                            "\n" * m.group(0).count("\n"), prose)
    found = [(prose.count("\n", 0, m.start()) + 1, m.group(1)) for m in LINK.finditer(prose)]
    found += [(prose.count("\n", 0, m.start()) + 1, m.group(1))
              for m in REFERENCE.finditer(prose)]
    return found


def slug(heading: str) -> str:
    """The id a code host gives a heading: lower case, punctuation dropped, spaces to -."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)     # a link: its text
    text = re.sub(r"[^\w\- ]", "", text.replace("`", "").strip().lower())
    return text.replace(" ", "-")


def anchors(text: str) -> set[str]:
    """The ids of a page's headings (a repeated heading gets -1, -2, ...)."""
    prose, _ = split_page(text)
    seen: dict[str, int] = {}
    for line in prose.split("\n"):
        match = HEADING.match(line)
        if match:
            base = slug(match.group(2))
            count = seen.get(base, 0)
            seen[base] = count + 1
    out = set()
    for base, count in seen.items():
        out |= {base} | {f"{base}-{k}" for k in range(1, count)}
    return out


# -- checking what a page names ---------------------------------------------------------

def _capture_help(argv: list[str]) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        try:
            cli_main(argv)
        except SystemExit:
            pass
    return out.getvalue()


@functools.lru_cache(maxsize=None)
def cli_help(sub: str, scenario: str | None = None) -> str:
    """``idobfuzzy SUB [SCENARIO] --help``, run in this process."""
    return _capture_help([sub, scenario, "--help"] if scenario else [sub, "--help"])


@functools.lru_cache(maxsize=None)
def script_help(*args: str) -> str:
    """``python ARGS --help`` in the project folder, in a fresh interpreter."""
    run = subprocess.run([sys.executable, *args, "--help"], cwd=ROOT, capture_output=True,
                         text=True, timeout=300)
    return run.stdout + run.stderr


def _missing_options(command: Command, help_text: str) -> list[str]:
    return [f"{command.target}: option {option} is not in its --help"
            for option in command.options
            if not re.search(rf"(?<![\w-]){re.escape(option)}(?![\w-])", help_text)]


def _project_module(spec) -> bool:
    origin = Path(spec.origin or next(iter(spec.submodule_search_locations or []), ""))
    try:
        relative = origin.resolve().relative_to(ROOT)
    except ValueError:
        return False
    return relative.parts[:1] not in ((".venv",), ("build",))


def check_command(command: Command) -> list[str]:
    """What ``command`` names that does not exist; [] when all of it does."""
    if PLACEHOLDER.search(command.target):
        return []
    if command.kind == "idobfuzzy":
        if command.target in ("-h", "--help"):
            return []                        # idobfuzzy --help: the list of subcommands
        if command.target not in COMMANDS:
            return [f"idobfuzzy {command.target}: no such subcommand (COMMANDS: "
                    f"{', '.join(COMMANDS)})"]
        if command.target == "scenario":
            name = command.args[0] if command.args else "NAME"
            if PLACEHOLDER.search(name):
                name = SCENARIO_NAMES[0]
            elif name not in SCENARIO_NAMES:
                return [f"idobfuzzy scenario {name}: no such scenario ({', '.join(SCENARIO_NAMES)})"]
            rest = Command(command.line, command.kind, f"scenario {name}", command.args[1:])
            return _missing_options(rest, cli_help("scenario", name))
        return _missing_options(command, cli_help(command.target))
    if command.kind == "module":
        try:
            spec = importlib.util.find_spec(command.target)
        except (ImportError, ValueError):
            spec = None
        if spec is None:
            return [f"python -m {command.target}: no such module"]
        if not command.options or not _project_module(spec):
            return []                        # a third-party module: it exists, that is all
        by_module = {module: sub for sub, (module, _) in COMMANDS.items() if sub != "scenario"}
        if command.target in by_module:
            return _missing_options(command, cli_help(by_module[command.target]))
        package, _, name = command.target.rpartition(".")
        if package == "scenarios.paper" and name in SCENARIO_NAMES:
            return _missing_options(command, cli_help("scenario", name))
        return _missing_options(command, script_help("-m", command.target))
    if not (ROOT / command.target).is_file():
        return [f"python {command.target}: no such file in the project folder"]
    return _missing_options(command, script_help(command.target)) if command.options else []


def check_link(page: Path, target: str) -> list[str]:
    """What is wrong with the link ``target`` on ``page``; [] for a good one."""
    if re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", target):
        return []                            # https:, mailto: ...: not followed
    path, _, anchor = target.partition("#")
    destination = (page.parent / path).resolve() if path else page
    if not destination.exists():
        return [f"link {target}: {path} does not exist"]
    if anchor and destination.suffix == ".md" and anchor not in anchors(destination.read_text()):
        return [f"link {target}: no heading #{anchor} in {destination.name}"]
    return []


def problems(page: Path) -> list[str]:
    """Every broken link and every command naming what does not exist, by line."""
    text = page.read_text()
    found = [f"{page.name}:{line}: {problem}"
             for line, target in links(text) for problem in check_link(page, target)]
    found += [f"{page.name}:{command.line}: {problem}"
              for command in commands(text) for problem in check_command(command)]
    return found


# -- the tests ----------------------------------------------------------------------------

@pytest.mark.parametrize("page", PAGES, ids=[p.relative_to(ROOT).as_posix() for p in PAGES])
def test_page_names_only_what_exists(page):
    assert problems(page) == []


def test_every_page_is_in_the_index_and_the_readme():
    index = (ROOT / "docs" / "README.md").read_text()
    readme = (ROOT / "README.md").read_text()
    for page in PAGES:
        if page.parent.name == "docs" and page.name != "README.md":
            assert f"]({page.name})" in index, page.name
            assert f"](docs/{page.name})" in readme, page.name


def test_readme_is_a_landing_page_with_the_quick_start_lines():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 150
    section = readme.split("\n## Quick start\n", 1)[1]
    _, blocks = split_page(section)
    assert [line for line in blocks[0][2] if line.strip()] == QUICK_START
    assert QUICK_START[1] in (ROOT / ".ci" / "run").read_text()


FAKE_PAGE = """\
# A page

## Its second heading

See [the index](index.md), [a gone page](gone.md), [here](#its-second-heading),
[nowhere](#no-such-heading) and [the web](https://example.org/x.md).

```bash
idobfuzzy run --fast --fmu-set native   # --fast is no option of run
python -m scenarios.no_such_module && python no_such_script.py
VAR=1 .venv/bin/idobfuzzy sweep --outer fuzzy --span 2 > sweep.log
```

```text
idobfuzzy frobnicate --not-a-command-here
```

Inline: `idobfuzzy scenario NAME --stop-time 300`, `idobfuzzy scenario fig7`,
`idobfuzzy tune --start 5.5 10 -0.0056 8.1 16 0.0018` and `python -m
pytest --no-such-pytest-option` (third party: only its existence is checked).
"""


def test_the_extractor_finds_the_commands_of_code_blocks_and_inline_code():
    found = [(c.line, c.kind, c.target, c.options) for c in commands(FAKE_PAGE)]
    assert found == [
        (9, "idobfuzzy", "run", ["--fast", "--fmu-set"]),
        (10, "module", "scenarios.no_such_module", []),
        (10, "file", "no_such_script.py", []),
        (11, "idobfuzzy", "sweep", ["--outer", "--span"]),
        (18, "idobfuzzy", "scenario", ["--stop-time"]),
        (18, "idobfuzzy", "scenario", []),
        (19, "idobfuzzy", "tune", ["--start"]),
        (19, "module", "pytest", ["--no-such-pytest-option"]),
    ]
    assert links(FAKE_PAGE) == [(5, "index.md"), (5, "gone.md"), (5, "#its-second-heading"),
                                (6, "#no-such-heading"), (6, "https://example.org/x.md")]
    assert anchors(FAKE_PAGE) == {"a-page", "its-second-heading"}
    assert slug("The Python FMUs (`master_vs_reference`)") == "the-python-fmus-master_vs_reference"


def test_the_checker_reports_a_broken_link_and_an_unknown_option(tmp_path):
    (tmp_path / "index.md").write_text("# Index\n")
    page = tmp_path / "page.md"
    page.write_text(FAKE_PAGE)
    assert problems(page) == [
        "page.md:5: link gone.md: gone.md does not exist",
        "page.md:6: link #no-such-heading: no heading #no-such-heading in page.md",
        "page.md:9: run: option --fast is not in its --help",
        "page.md:10: python -m scenarios.no_such_module: no such module",
        "page.md:10: python no_such_script.py: no such file in the project folder",
        "page.md:18: idobfuzzy scenario fig7: no such scenario "
        f"({', '.join(SCENARIO_NAMES)})",
    ]
