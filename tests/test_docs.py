"""The documentation stands alone: links resolve, nothing cites what a reader cannot see.

* Every relative link and image in README.md and docs/*.md points to a file of the
  repository, and a ``#anchor`` to a Markdown file names one of its headings (GitHub's
  anchor rules).
* README.md, docs/*.md, the docstrings and comments of the Python sources and the scenario
  files never mention the physics contract's former file name, a path outside the
  repository, or the project's issue tracker ("issue 3", "the issue"); the docs do not
  speak of sessions either.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path
from urllib.parse import unquote

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = sorted([ROOT / "README.md", *(ROOT / "docs").glob("*.md")])

_FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.MULTILINE | re.DOTALL)
_CODE_SPAN = re.compile(r"`+[^`\n]*`+")
_INLINE_LINK = re.compile(
    r"!?\[(?P<text>[^\]]*)\]\((?P<target><[^>]*>|[^)\s]*)(?:\s+\"[^\"]*\")?\)"
)
_REF_LINK = re.compile(r"^\s{0,3}\[[^\]]+\]:\s*(?P<target>\S+)", re.MULTILINE)
_HTML_LINK = re.compile(r"<(?:a|img)\b[^>]*\b(?:href|src)=\"(?P<target>[^\"]+)\"", re.IGNORECASE)
_HEADING = re.compile(r"^\s{0,3}(#{1,6})\s+(?P<text>.*?)\s*#*\s*$", re.MULTILINE)


def _strip_code(text: str) -> str:
    """The Markdown text without fenced code blocks and code spans (links there are code)."""
    return _CODE_SPAN.sub("", _FENCE.sub("", text))


def github_anchor(heading: str) -> str:
    """GitHub's anchor of a heading: the rendered text, lower case, punctuation removed
    (letters, digits, ``_``, ``-`` and spaces kept), spaces turned into hyphens."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # links: their text
    text = re.sub(r"<[^>]+>", "", text)  # inline HTML
    text = text.replace("`", "")
    text = re.sub(r"(\*+|(?<!\w)_+|_+(?!\w))", "", text)  # emphasis markers
    text = text.strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    """The anchors of the headings of a Markdown file (duplicates get -1, -2, ...)."""
    seen: dict[str, int] = {}
    out = set()
    for m in _HEADING.finditer(_FENCE.sub("", path.read_text(encoding="utf-8"))):
        base = github_anchor(m.group("text"))
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f"{base}-{n}")
    return out


def links(path: Path) -> list[str]:
    """Every link target of a Markdown file (inline, reference-style, HTML)."""
    text = _strip_code(path.read_text(encoding="utf-8"))
    found = [m.group("target").strip("<>") for m in _INLINE_LINK.finditer(text)]
    found += [m.group("target") for m in _REF_LINK.finditer(text)]
    found += [m.group("target") for m in _HTML_LINK.finditer(text)]
    return found


def _is_external(target: str) -> bool:
    return bool(re.match(r"^[a-z][a-z0-9+.-]*:", target, re.IGNORECASE))


def broken_links(path: Path) -> list[str]:
    """The relative links of ``path`` that do not resolve, with the reason."""
    problems = []
    for target in links(path):
        if not target or _is_external(target):
            continue
        file_part, _, anchor = target.partition("#")
        dest = path if not file_part else (path.parent / unquote(file_part)).resolve()
        if file_part and file_part.startswith("/"):
            problems.append(f"{target}: absolute path")
            continue
        if not dest.is_relative_to(ROOT):
            problems.append(f"{target}: outside the repository")
            continue
        if not dest.exists():
            problems.append(f"{target}: no such file")
            continue
        if anchor and dest.suffix == ".md" and unquote(anchor) not in anchors(dest):
            problems.append(f"{target}: no heading with anchor #{anchor} in {dest.name}")
    return problems


def test_github_anchor_rules():
    assert github_anchor("Ports (MODEL.md section 3)") == "ports-modelmd-section-3"
    assert github_anchor("The FMUs: `AWEKite.fmu` and `SparPlatform.fmu`") == (
        "the-fmus-awekitefmu-and-sparplatformfmu"
    )
    assert github_anchor("Platform unit (`platform_unit`)") == "platform-unit-platform_unit"
    assert github_anchor("Corrections to the paper's equations") == (
        "corrections-to-the-papers-equations"
    )
    assert github_anchor("1. The layers") == "1-the-layers"
    assert github_anchor("eta = y_P,peak / F_y,peak, wave A") == "eta--y_ppeak--f_ypeak-wave-a"
    assert github_anchor("See [model](model.md#x) **now**") == "see-model-now"


def test_link_checker_finds_broken_links(tmp_path, monkeypatch):
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    (tmp_path / "a.md").write_text("# Title\n\n## Part two\n", encoding="utf-8")
    doc = tmp_path / "b.md"
    doc.write_text(
        "[ok](a.md#part-two) [self](#here) [bad anchor](a.md#part-three) [gone](c.md)\n"
        "[out](../elsewhere.md) [web](https://example.org/x.md) `[code](nowhere.md)`\n\n"
        "## Here\n",
        encoding="utf-8",
    )
    problems = broken_links(doc)
    assert len(problems) == 3, problems
    assert any("part-three" in p for p in problems)
    assert any(p.startswith("c.md") for p in problems)
    assert any("outside the repository" in p for p in problems)


@pytest.mark.parametrize("path", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(path: Path):
    assert broken_links(path) == []


def _tracked(*patterns: str) -> list[Path]:
    """Tracked files matching the patterns (all matching files if git is unavailable)."""
    try:
        out = subprocess.run(
            ["git", "ls-files", "-z", "--", *patterns],
            cwd=ROOT,
            capture_output=True,
            check=True,
            text=True,
        ).stdout
        files = [ROOT / f for f in out.split("\0") if f]
    except (OSError, subprocess.CalledProcessError):
        files = [f for p in patterns for f in ROOT.glob(p)]
    return [f for f in files if f.exists()]


#: Wording that refers to material outside the repository, for every checked file.
FORBIDDEN = {
    "the former contract file": re.compile(r"MODEL\.md"),
    "a path outside the repository": re.compile(r"\.\./shared|\.\./reference|/work/"),
    "the paper's redacted copy": re.compile(r"seed-paper"),
    "an issue number": re.compile(r"\b[Ii]ssues? #?\d+"),
    "an issue reference": re.compile(r"\b[Tt]he issue\b"),
}
#: Extra wording the user-facing docs must avoid (``session`` is a pytest term in code).
FORBIDDEN_IN_DOCS = {
    "a session": re.compile(r"\b[Ss]essions?\b"),
}


def _violations(path: Path, patterns: dict[str, re.Pattern[str]]) -> list[str]:
    out = []
    for lineno, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        for what, pattern in patterns.items():
            if pattern.search(line):
                out.append(f"{path.relative_to(ROOT)}:{lineno}: {what}: {line.strip()}")
    return out


def test_docs_cite_nothing_outside_the_repository():
    found = []
    for path in DOCS:
        found += _violations(path, {**FORBIDDEN, **FORBIDDEN_IN_DOCS})
    assert found == []


def test_sources_cite_nothing_outside_the_repository():
    this = Path(__file__).resolve()
    found = []
    for path in _tracked("*.py", "scenarios/*.yaml", "scenarios/**/*.yaml", "*.c", "*.toml"):
        if path.resolve() != this:
            found += _violations(path, FORBIDDEN)
    assert found == []


def _ci_quickstart():
    import importlib.util

    spec = importlib.util.spec_from_file_location("ci_quickstart", ROOT / ".ci" / "quickstart.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_ci_runs_the_readme_quick_start_verbatim():
    """(j): CI's commands are the README's: `.ci/run` takes them from the README's
    quick-start block and sets no environment variable of its own."""
    commands = _ci_quickstart().quickstart_commands(ROOT / "README.md")
    assert len(commands) == 2
    install, tests = commands
    assert "pip install" in install and "awe-cosim run" in install
    assert tests.strip() == "python -m pytest -q"
    script = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert "quickstart.py" in script and 'eval "$line"' in script
    code = [ln.split("#", 1)[0].strip() for ln in script.splitlines()]
    for line in code:
        # no `export X=...`, no `X=... cmd`, no `env X=...`: only what the README sets
        assert not line.startswith(("export ", "env ")), line
        assert not re.match(r"^[A-Z_][A-Z0-9_]*=", line), line
        assert "pytest" not in line and "pip install" not in line, line


def test_ci_installs_chromium_before_the_quick_start_and_never_fails_on_it(tmp_path):
    """The report's browser test has Chromium in CI where apt can install it; where it
    cannot, the install is skipped (the test skips with its reason), CI goes on."""
    script = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    lines = script.splitlines()
    apt = next(i for i, ln in enumerate(lines) if "apt-get install" in ln)
    assert apt < next(i for i, ln in enumerate(lines) if 'eval "$line"' in ln)
    assert " -y " in lines[apt] and " -q " in lines[apt]
    # the install step alone, without apt-get on the PATH: exits 0 and says why
    start = next(i for i, ln in enumerate(lines) if "Chromium" in ln and "echo" in ln)
    end = next(i for i in range(apt, len(lines)) if lines[i].strip() == "fi")
    step = tmp_path / "step.sh"
    step.write_text("set -euo pipefail\n" + "\n".join(lines[start : end + 1]) + "\n")
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for tool in ("bash", "echo"):
        found = shutil.which(tool)
        if found:
            (bin_dir / tool).symlink_to(found)
    proc = subprocess.run(
        [shutil.which("bash") or "/bin/bash", str(step)],
        env={"PATH": str(bin_dir)},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert "chromium not installed" in proc.stdout
    # an apt-get that fails (no root, no network): the same
    fake = bin_dir / "apt-get"
    fake.write_text(f"#!{shutil.which('bash') or '/bin/bash'}\nexit 100\n")
    fake.chmod(0o755)
    proc = subprocess.run(
        [shutil.which("bash") or "/bin/bash", str(step)],
        env={"PATH": str(bin_dir)},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert "chromium not installed" in proc.stdout


def test_quick_start_reader_fails_loudly(tmp_path):
    """A README without the block is an error of CI, not an empty run."""
    readme = tmp_path / "README.md"
    readme.write_text("# x\n\n## Quick start\n\nno block here\n\n## Usage\n", encoding="utf-8")
    with pytest.raises(SystemExit, match="no ```bash block"):
        _ci_quickstart().quickstart_commands(readme)
    readme.write_text("# x\n", encoding="utf-8")
    with pytest.raises(SystemExit, match="no line"):
        _ci_quickstart().quickstart_commands(readme)


# ---------------------------------------------------------------- quoted defaults
#: "`section.field` = VALUE" or "`section.field` (default VALUE" in prose: a default
#: quoted by the docs.
_QUOTED_DEFAULT = re.compile(
    r"`(?P<key>[a-z_]+\.[a-z_0-9]+)`\s*(?:\(\s*default\s+|=\s*)\$?(?P<value>-?\d[\d,]*(?:\.\d+)?(?:[eE][+-]?\d+)?)"
)


def _scenario_default(key: str) -> object:
    from orchestrator.scenario.model import Scenario

    node: object = Scenario().to_dict()
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return KeyError
        node = node[part]
    return node


def quoted_default_mismatches(text: str, where: str) -> list[str]:
    """Defaults the text quotes (:data:`_QUOTED_DEFAULT`) that differ from the scenario's.

    A quoted number is compared to its printed digits (0.6466 quotes 0.64660 but not
    0.6465); keys that are not scenario parameters, and parameters whose default is not
    a number (null: a computed default), are left alone.
    """
    out = []
    for m in _QUOTED_DEFAULT.finditer(_FENCE.sub("", text)):
        value = _scenario_default(m.group("key"))
        if value is KeyError or isinstance(value, bool) or not isinstance(value, (int, float)):
            continue
        quoted = m.group("value").replace(",", "")
        decimals = len(quoted.split(".")[1]) if "." in quoted and "e" not in quoted.lower() else 0
        if "e" in quoted.lower():
            same = abs(float(quoted) - value) <= 1e-9 * abs(value)
        else:
            same = abs(float(quoted) - value) <= 0.5 * 10.0**-decimals * (1 + 1e-12)
        if not same:
            out.append(f"{where}: `{m.group('key')}` quoted as {quoted}, default {value!r}")
    return out


def test_quoted_defaults_checker_finds_a_drifted_number():
    text = (
        "gain `planner.frequency_feedback_gain` (default 0.5; zero is the paper's law),\n"
        "`kite.lift_coefficient` = 0.6466 and `kite.lift_coefficient` = 0.6465, "
        "`simulation.max_output_mb` = 5 (null by default), `not.a_key` = 3"
    )
    problems = quoted_default_mismatches(text, "t.md")
    assert len(problems) == 2, problems
    assert "frequency_feedback_gain` quoted as 0.5" in problems[0]
    assert "quoted as 0.6465" in problems[1]


@pytest.mark.parametrize("path", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_docs_quote_the_code_defaults(path: Path):
    """Every default the docs quote is the code's (numbers in prose cannot drift)."""
    where = str(path.relative_to(ROOT))
    assert quoted_default_mismatches(path.read_text(encoding="utf-8"), where) == []


# ---------------------------------------------------------------- the site
def test_docs_site_builds_in_strict_mode(tmp_path):
    """mkdocs.yml builds the site with no warning: every page in the navigation, every
    link and anchor resolves (the ``docs`` extra, part of ``all``)."""
    pytest.importorskip("mkdocs", reason="the docs extra is not installed")
    pytest.importorskip("material", reason="the docs extra is not installed")
    res = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={**__import__("os").environ, "NO_MKDOCS_2_WARNING": "1"},
        timeout=600,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    assert (tmp_path / "site" / "model" / "index.html").is_file()


def test_every_doc_page_is_in_the_site_navigation():
    import yaml

    def pages(node):
        if isinstance(node, str):
            yield node
        elif isinstance(node, list):
            for item in node:
                yield from pages(item)
        elif isinstance(node, dict):
            for value in node.values():
                yield from pages(value)

    class Loader(yaml.SafeLoader):  # mkdocs' !ENV tag: its default value
        pass

    Loader.add_constructor("!ENV", lambda loader, node: loader.construct_sequence(node)[-1])
    config = yaml.load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"), Loader=Loader)
    nav = set(pages(config["nav"]))
    docs = ROOT / "docs"
    on_disk = {p.relative_to(docs).as_posix() for p in docs.glob("*.md")}
    on_disk |= {p.relative_to(docs).as_posix() for p in docs.glob("tutorials/*.py")}
    assert on_disk - nav == set(), "pages missing from mkdocs.yml's nav"
    assert nav - on_disk == set(), "nav entries without a page"


def test_the_schemes_table_is_the_registry():
    """docs/architecture.md lists the coupling schemes as the registry declares them."""
    from orchestrator.master.schemes import markdown_table

    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    assert markdown_table() in text, (
        "the table of docs/architecture.md (Add a scheme) is stale: paste "
        "orchestrator.master.schemes.markdown_table()"
    )
