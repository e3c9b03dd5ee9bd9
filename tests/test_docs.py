"""The docs stay true to the code: every file, module, class and function that README.md and
docs/*.md name in backticks exists where they say (read from the source, nothing imported), and
no results file or doc holds a machine's absolute path."""

import ast
import re
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# README.md, docs/*.md and the notes of docs/notes/
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")),
        *sorted((ROOT / "docs/notes").glob("*.md"))]
# what a repository path starts with
TOP = ("hepi", "tests", "benchmarks", "scripts", "examples", "configs", "docs")
# where a bare file name (`kl.py`) is looked up
CODE_DIRS = ("hepi", "tests", "benchmarks", "scripts", "examples")
SPAN = re.compile(r"`([^`\n]+)`")
PATH = re.compile(rf"^(?:{'|'.join(TOP)})/[\w./-]*$")
DOTTED = re.compile(r"^(?![\w.]+\.(?:py|md|yaml|json)$)(hepi(?:\.\w+)+)(?:\(.*\))?$")
FILE = re.compile(r"^[\w-]+\.(?:py|sh)$")  # a source file (not a run's eval.json or config.yaml)
# a code name in a table row or before "of / in `file.py`": a class, a CONSTANT or a function call
NAME = re.compile(r"^(?:([A-Z][A-Za-z0-9]*[a-z][A-Za-z0-9]*|_?[A-Z][A-Z0-9_]+)|(\w+)\(.*\))$")
NAMES_IN = re.compile(r"((?:`\w+`(?:, | or | and ))*`\w+`) (?:in|of) `([\w/.-]+\.py)`")
# a machine's absolute path (the roots of Linux and macOS home, temporary and scratch folders)
LINK = re.compile(r"\]\(([^)\s]+)\)")  # a markdown link's target: ](path#anchor)
ABSOLUTE = re.compile(r"(?<![\w.-])/(?:home|root|tmp|work|Users|mnt|scratch|private|var/folders)/")


def _spans(doc: Path) -> list[str]:
    return SPAN.findall(doc.read_text())


@cache
def _tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text())


def _top_names(path: Path) -> set[str]:
    """The names a module defines or imports at its top level."""
    names = set()
    for node in _tree(path).body:
        if isinstance(node, ast.FunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Assign | ast.AnnAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names |= {t.id for t in targets if isinstance(t, ast.Name)}
        elif isinstance(node, ast.Import | ast.ImportFrom):
            names |= {(a.asname or a.name).split(".")[0] for a in node.names}
    return names


def _all_names(path: Path) -> set[str]:
    """Every function, class and assigned name of a module, at any depth (methods, class constants)."""
    names = set(_top_names(path))
    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.FunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            names |= {t.id for t in node.targets if isinstance(t, ast.Name)}
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return names


def _module_file(parts: list[str]) -> Path | None:
    base = ROOT.joinpath(*parts)
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def _dotted_exists(dotted: str) -> bool:
    """Whether ``hepi.a.b.Name[.member]`` names a module, or a name (and a member of it) defined in one."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        module = _module_file(parts[:cut])
        if module is None:
            continue
        rest = parts[cut:]
        if not rest:
            return True
        if rest[0] not in _top_names(module):
            return False
        return len(rest) == 1 or (len(rest) == 2 and rest[1] in _all_names(module))
    return False


@cache
def _code_files() -> dict[str, list[Path]]:
    files: dict[str, list[Path]] = {}
    for folder in CODE_DIRS:
        for path in (ROOT / folder).rglob("*"):
            if path.is_file() and "__pycache__" not in path.parts:
                files.setdefault(path.name, []).append(path)
    return files


def _resolve(name: str) -> list[Path]:
    """A file a doc names: a repository path, or a bare file name found in the code folders."""
    return [ROOT / name] if "/" in name else _code_files().get(name, [])


def test_every_repository_path_a_doc_names_exists():
    missing = [(doc.name, span) for doc in DOCS for span in _spans(doc)
               if PATH.match(span) and not (ROOT / span).exists()]
    assert not missing, missing


def test_every_file_name_a_doc_names_exists():
    missing = [(doc.name, span) for doc in DOCS for span in _spans(doc)
               if FILE.match(span) and not _resolve(span)]
    assert not missing, missing


def test_every_hepi_module_class_and_function_a_doc_names_exists():
    missing = [(doc.name, span) for doc in DOCS for span in _spans(doc)
               if (m := DOTTED.match(span)) and not _dotted_exists(m.group(1))]
    assert not missing, missing


def test_a_name_said_to_be_in_a_file_is_defined_there():
    """ "`ALGOS` in `hepi/rl/losses.py`", "`MODELS` of `benchmarks/networks.py`"."""
    wrong = []
    for doc in DOCS:
        for names, file in NAMES_IN.findall(doc.read_text()):
            paths = [p for p in _resolve(file) if p.is_file()]
            defined = set().union(*(_all_names(p) for p in paths)) if paths else set()
            wrong += [(doc.name, name, file) for name in re.findall(r"`(\w+)`", names) if name not in defined]
    assert not wrong, wrong


def _architecture_rows() -> list[tuple[list[Path], str]]:
    """ARCHITECTURE.md's module tables: (the row's files, its description), each file under the
    folder of the table's heading ("### `hepi/rl/` - learning")."""
    rows, folder = [], None
    for line in (ROOT / "docs" / "ARCHITECTURE.md").read_text().splitlines():
        heading = re.match(r"^#+ `(hepi/[\w/]*)`", line)
        if heading:
            folder = ROOT / heading.group(1)
        elif line.startswith("#"):
            folder = None
        elif folder is not None and line.startswith("| `"):
            modules, description = line.split(" | ", 1)
            files = []
            for name in SPAN.findall(modules):
                path = folder / name
                files.append(path / "__init__.py" if name.endswith("/") else path)
            rows.append((files, description))
    return rows


def test_architecture_tables_name_what_each_module_defines():
    rows = _architecture_rows()
    assert len(rows) > 40  # every module of the package has its row
    wrong = []
    for files, description in rows:
        assert all(f.is_file() for f in files), files
        defined = set().union(*(_all_names(f) for f in files))
        for span in SPAN.findall(description):
            m = NAME.match(span)
            name = m and (m.group(1) or m.group(2))
            if name and name not in defined:
                wrong.append(([f.name for f in files], span))
    assert not wrong, wrong


@pytest.mark.parametrize("folder, pattern", [("benchmarks/results", "*.json"), ("docs", "*.md"),
                                             ("docs", "*.json"), ("docs", "*.csv")])
def test_results_and_docs_hold_no_absolute_paths(folder, pattern):
    """Results name runs by their directory's name; a machine's paths mean nothing elsewhere."""
    found = [str(p.relative_to(ROOT)) for p in sorted((ROOT / folder).rglob(pattern))
             if ABSOLUTE.search(p.read_text())]
    assert not found, found


def _anchor(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped (but - and _), spaces to -."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _anchors(doc: Path) -> set[str]:
    return {_anchor(line.lstrip("#")) for line in doc.read_text().splitlines() if line.startswith("#")}


def test_every_relative_link_of_a_doc_resolves():
    """[text](path) and [text](path#anchor) in README.md, docs/*.md and docs/notes/*.md: the file exists
    and, where an anchor is given in a markdown file, it names one of its headings."""
    broken = []
    for doc in DOCS:
        for target in LINK.findall(doc.read_text()):
            if re.match(r"^[a-z]+:", target):  # http:, https:, mailto:
                continue
            path, _, anchor = target.partition("#")
            file = (doc.parent / path).resolve() if path else doc
            if not file.exists():
                broken.append((doc.name, target))
            elif anchor and file.suffix == ".md" and anchor not in _anchors(file):
                broken.append((doc.name, target))
    assert not broken, broken


def test_a_results_section_a_doc_or_the_code_names_exists():
    """ "docs/RESULTS.md, Learning" or 'docs/RESULTS.md, "The paper's claims"' names a heading of
    RESULTS.md (the first words of one, for a bare name)."""
    headings = [line.lstrip("#").strip() for line in (ROOT / "docs" / "RESULTS.md").read_text().splitlines()
                if line.startswith("#")]
    ref = re.compile(r"RESULTS\.md,\s+(?:\"([^\"]+)\"|([A-Z][\w'-]*(?: [A-Z][\w'-]*)*))")
    files = [*DOCS, *(p for folder in ("hepi", "configs", "benchmarks", "tests", "scripts")
                      for p in (ROOT / folder).rglob("*") if p.suffix in (".py", ".yaml", ".md"))]
    missing = []
    for file in files:
        for quoted, bare in ref.findall(" ".join(file.read_text().split())):
            name = quoted or bare
            if not any(h == name or (bare and h.startswith(name)) for h in headings):
                missing.append((file.name, name))
    assert not missing, missing
