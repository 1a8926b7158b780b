"""List numbers typed into the book's prose that are not inserted from a cell.

Every number the book states about a run must come from the cell that computed it (a
myst-nb ``glue`` role such as ``{glue:text}`key```). This script reads the markdown cells
of ``book/*.ipynb`` and reports every digit that is left once the following are removed:

- glue roles, inline code, fenced blocks (code, ``{literalinclude}``, notes keep their
  prose), math ``$ ... $`` and ``$$ ... $$`` (equations and their arithmetic are
  definitions, not results), link targets, headings, and the Exercises section (it
  proposes settings to try, it reports nothing);
- references: equation, figure, table, section, algorithm, line, chapter, exercise and
  reference numbers, start names (S1, S2), years of citations, list markers;
- the allow-list below: the paper's constants and the book's definitions, each matched
  with its context and a reason.

Usage::

    python tools/check_typed_numbers.py            # all of book/*.ipynb
    python tools/check_typed_numbers.py book/03_dqn.ipynb --count

Prints ``notebook  cell N: <number> in: <sentence>`` per finding and exits with status 1
if there is any (0 if none; 2 on bad input).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

#: Numbers allowed with their context: (regular expression, reason). A pattern is removed
#: from the prose before digits are looked for, so it must be specific to a definition.
ALLOWED: list[tuple[str, str]] = [
    # the environment's rewards and limits (PortDockingEnv's docstring; paper Section IV)
    (r"[−-]\s?0\.1\b", "step cost"),
    (r"\+\s?10\b", "berth reward"),
    (r"[−-]\s?10\b", "collision penalty; -0.1/(1-0.99)"),
    (r"\b400[- ]step", "the registered env's time limit"),
    (r"\b100[- ]step", "training-episode length with exploring starts (a setting)"),
    (r"\b0\.5\b(?= by default)", "default innermost expansion penalty"),
    (r"\bcosts? (?:at least )?0\.1\b", "the step cost"),
    (r"\bfive times the step cost", "0.5 / 0.1"),
    # the book's discount (the near-optimal thresholds are glued from portdock.exact.evaluation)
    (r"\\gamma\s*=\s*0\.99\b|\(1 - 0\.99\)|uses \$0\.99\$|gamma 0\.99\b", "the book's discount"),
    (r"\b0\.01\b(?= of the optimum)", "docking-probability tolerance"),
    (r"\b(three|3) evaluations in a row", "the counting rule"),
    # the paper's Table II and its definitions
    (r"\b0\.9\b", "Table II's discount"),
    (r"(?:α|\\alpha|β|\\beta)\s*=\s*(?:β\s*=\s*|\\beta\s*=\s*)?0\.5\b", "Table II's PER exponents"),
    (r"\b10\^\{-4\}|10\^\{-3\}", "Table II's / the book's learning rate"),
    (r"\b10 parallel nodes", "Table II's wording"),
    (r"\b1 ?000\b(?= env steps)", "evaluation period (a setting)"),
    # definitions of the world, the features and the data structures
    (r"\b\d+\s*(?:×|\\times|x)\s*\d+\b", "grid, window and picture sizes (definitions)"),
    (r"\(4-connected\)|\b4-connected", "connectivity (definition)"),
    (r"\bPython 3\.11\b", "the Python version the pins need"),
    (r"0\.299R \+ 0\.587G \+ 0\.114B", "luma weights"),
    (r"\bnode \d+|nodes \d+(?: to \d+)?|children \$?2i\$? and \$?2i\s?\+\s?1", "sum-tree layout"),
    (r"\b(?:none|low|medium|high) \d\b", "depth rule's table"),
    (r"\b0\.25\b(?=\))", "complexity threshold"),
    (r"\b0[–-]2 cells\b", "drift range"),
    (r"\bk\s*=\s*1,\s*\\dots,\s*d\b|j = 0, \\dots, 5", "index ranges"),
    (r"\b[αβ] ?= ?[01]\b|\\(?:alpha|beta)\s*=\s*[01]\b|\\alpha \\in \[0, 1\]", "limiting cases of PER"),
    (r"\\epsilon\s*[>=]\s*0|\\beta < 1|β < 1", "PER's epsilon"),
    (r"\\gamma\s*=\s*1\b|gamma=1", "undiscounted return"),
    (r"\bO\(\\log N\)", "complexity"),
    (r"\bscores? 0\b|scores? 1\b", "score scale"),
    # PBT (paper Section III.D, steps 1-6) and its settings
    (r"\b[Ss]teps? [1-6]\b(?! env)", "the paper's PBT steps 1-6"),
    (r"\b(?:bottom|top)(?: |-)20 ?%", "truncation selection"),
    (r"U?\[?0\.8, ?1\.2\]?", "the perturbation factor"),
    (r"\b(?:10|ten) members\b|Table II: 10\b|\b10 ?(?:to|-|–) ?80 models|up to 80 members",
     "Table II's population and the paper's range"),
    (r"\b40 members\b", "the PBT benchmark's population (a setting)"),
    # eq. (7)'s range and peak
    (r"\b(?:starts at(?: exactly)?|exceeds|stays at|at exactly|peaks at|towards|near) [01]\b"
     r"|\bfrom 1 to\b|\bis 0 at\b", "the range of eq. (7)'s epsilon"),
    (r"\b36 env steps|(?:delta|δ) = 36|t \+ δ = 36", "eq. (7)'s peak, derived in the text"),
    # the paper-scale task and the learner's shape
    (r"[−-]\s?50\b", "the paper task's collision penalty"),
    (r"\(128, 128\)|\b16 episodes|\b2 gradient steps of 64", "the learner's settings"),
    (r"\b5 m\b", "cell size"),
    (r"pushed 0, 1 or 2 cells|a base of 1, 2 or 3 layers|\bat most 4\b", "wind and depth rules"),
    # routes
    (r"\b0\.5 cells\b|\brepair level 2\b|\bdegree 3\b", "route settings (min clearance, repair, B-spline)"),
    (r"\b0 is east, 90° north|\b1 is the berth|\b1 means next to a pier", "definitions of axes and scales"),

    (r"\b80 ?% power|\b95 ?% (?:CI|confidence|bootstrap)", "the statistics' power and confidence levels"),
]

REFERENCES = [
    r"(?i:\b(?:eqs?|equations?))\.?\s*\(?\d+\)?(?:\s*(?:[-–,]|and|to)\s*\(?\d+\)?)*",
    r"\bFigs?\.\s*\d+(?:\s*\([a-z]\))?(?:\s*(?:[-–,]|and|to)\s*\d+)*",
    r"\b(?:Table|Section)s?\s+[IVX]+(?:\.[A-Z])?",
    r"\bAlgorithm\s+\d+",
    r"\blines?\s+\d+(?:\s*(?:[-–,]|and|to)\s*\d+)*",
    r"\b[Cc]hapters?\s+\d+(?:\s*(?:[-–,]|and|to|or)\s*\d+)*",
    r"\b[Ee]xercises?\s+\d+",
    r"\breference\s*\[\d+\]|\[\d+\]",
    r"\bS[12]\b",
    r"\(?\b(?:19[5-9]\d|20[0-3]\d)\)?",  # years of citations
    r"\\tag\{\d+\}",
    r"\b\d{2}_[a-z_]+",  # chapter file names
]

_FENCE = re.compile(r"^(```+|~~~+).*?^\1\s*$", re.M | re.S)
_DISPLAY_MATH = re.compile(r"\$\$.*?\$\$", re.S)
_GLUE = re.compile(r"\{glue(?::\w+)?\}`[^`]*`")
_ROLE = re.compile(r"\{(?:term|ref|numref|doc|eq|download)\}`[^`]*`")
_CODE = re.compile(r"`[^`]*`")
_LINK = re.compile(r"\]\([^)]*\)")
_HTML_COMMENT = re.compile(r"<!--.*?-->", re.S)
_LIST = re.compile(r"^\s*\d+\.\s", re.M)
_NUMBER = re.compile(r"\d[\d ,.]*\d|\d")
_SENTENCE = re.compile(r"(?<![Ee]q\.)(?<![Ee]qs\.)(?<!Fig\.)(?<!Figs\.)(?<!al\.)(?<!vs\.)(?<!e\.g\.)(?<!i\.e\.)(?<=[.!?])\s+(?=[A-Z*(])")
_INLINE_MATH = re.compile(r"(?<!\\)\$[^$]+\$")
_HEADING = re.compile(r"^#+ .*$", re.M)
_EXERCISES = re.compile(r"^#+\s*Exercises\b.*", re.M | re.S)


def _fences(text: str) -> str:
    """Fenced blocks: code and includes go; the prose of note/admonition blocks stays."""
    def keep(m):
        first = m.group(0).splitlines()[0]
        if re.match(r"^(```+|~~~+)\{(note|warning|important|tip|admonition|margin)\}", first):
            return "\n".join(m.group(0).splitlines()[1:-1])
        return ""
    return _FENCE.sub(keep, text)


def clean(text: str) -> str:
    """The prose of one markdown cell with everything that may hold digits legitimately removed."""
    text = _HTML_COMMENT.sub(" ", _fences(text))
    for pattern in (_GLUE, _ROLE, _CODE, _LINK, _INLINE_MATH):
        text = pattern.sub(" ", text)
    text = _LIST.sub(" ", text)
    for pattern in REFERENCES + [p for p, _ in ALLOWED]:
        text = re.sub(pattern, " ", text)
    return text


def findings(notebook: Path):
    """``(cell index, number, sentence)`` for each typed number in ``notebook``'s markdown cells."""
    nb = json.loads(notebook.read_text(encoding="utf-8"))
    for index, cell in enumerate(nb.get("cells", [])):
        if cell.get("cell_type") != "markdown":
            continue
        source = _EXERCISES.sub("", "".join(cell.get("source", [])))
        source = _LIST.sub(" ", _HEADING.sub(" ", _DISPLAY_MATH.sub(" (display math) ", _fences(source))))
        for sentence in _SENTENCE.split(re.sub(r"\s+", " ", source)):
            rest = clean(sentence)
            for number in _NUMBER.findall(rest):
                yield index, number.strip(" ,."), sentence.strip()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("notebooks", nargs="*", type=Path,
                        help="notebooks to check (default: book/*.ipynb next to this script)")
    parser.add_argument("--count", action="store_true", help="print only the count per notebook")
    args = parser.parse_args(argv)
    paths = args.notebooks or sorted((Path(__file__).resolve().parents[1] / "book").glob("*.ipynb"))
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        print(f"no such notebook: {', '.join(missing)}; give paths to .ipynb files", file=sys.stderr)
        return 2
    total = 0
    for path in paths:
        found = list(findings(path))
        total += len(found)
        if args.count:
            print(f"{path.name}: {len(found)}")
            continue
        for index, number, sentence in found:
            print(f"{path.name}  cell {index}: {number}  in: {sentence}")
    print(f"{total} typed number(s) in {len(paths)} notebook(s)")
    return 1 if total else 0


if __name__ == "__main__":
    sys.exit(main())
