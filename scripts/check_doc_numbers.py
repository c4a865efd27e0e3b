#!/usr/bin/env python3
"""Quoted numbers cannot go stale: checks README.md, docs/*.md and docs/results/*.md.

usage: /usr/bin/python3 scripts/check_doc_numbers.py [--root DIR]

1. Every number quoted in prose carries a marker right after it that names its source, a cell of a
   Markdown table in a results file:

       8 of 2,296<!-- from: docs/results/paper_streaks_kappa100.md | m (SI) & moving | streaks -->

   `from: PATH[#HEADING] | ROW | COLUMN[ | n=K]`: PATH from the repository root; #HEADING (a
   heading's GitHub anchor) limits the search to that section; ROW is the row's first cell texts,
   in order, joined by ` & `; COLUMN is the header text; n=K takes the K-th number of the cell
   (default 1); a `|` inside a cell or a header is written `\\|`, as in the table. Exactly one cell
   must match. The number just before the marker (an optional unit of
   up to 3 characters and `**` may follow it) must equal the cell's number rounded to the decimals
   (or, in e-notation, the significant digits) the prose shows; `,` and thin spaces group digits.
2. Every docs/results/*.md but README.md is written by a step of scripts/reproduce.sh (its STEPS
   list names the file) and names the command that produced it (a line starting with "command"
   followed by a ```sh block) and the revision ("revision: " and a git hash) -- or it is a prose page
   (the `prose` step) that carries at least one marker.
Exit 0 when everything matches, 1 with one line per mismatch otherwise.
"""
import argparse
import glob
import math
import os
import re
import sys

MARKER = re.compile(r"<!--\s*from:\s*(.*?)\s*-->")
# The number before a marker: digits with , or thin-space grouping, a fraction, an exponent; then an
# optional short unit (%, s, ms, µs, m, ×) and optional bold.
NUMBER_BEFORE = re.compile(
    r"(?P<num>[-−+]?\d[\d,\u2009\u202f]*(?:\.\d+)?(?:[eE][-−+]?\d+)?)"
    r"(?P<unit>\s?[^\s\d<>|()\[\]]{1,3})?\**\s*$")
CELL_NUMBER = re.compile(r"[-−+]?\d[\d,]*(?:\.\d+)?(?:[eE][-−+]?\d+)?")
REVISION = re.compile(r"^revision:\s+[0-9a-f]{7,40}(-dirty)?\b", re.M)
COMMAND = re.compile(r"^command[^\n]*\n\s*\n?```sh\n", re.M)


def slug(heading):
    t = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return t.replace(" ", "-")


def clean(cell):
    return cell.strip().strip("*").strip("`").strip()


def tables(path, anchor):
    """(header, rows) of every Markdown table in the file (in the section `anchor` if given)."""
    lines = open(path, encoding="utf-8").read().split("\n")
    out, in_code, level, header, rows = [], False, None, None, []
    active = anchor is None
    for line in lines + [""]:
        if line.startswith("```"):
            in_code = not in_code
        m = None if in_code else re.match(r"^(#+)\s+(.*)$", line)
        if m:
            if anchor is not None:
                if slug(m.group(2)) == anchor:
                    active, level = True, len(m.group(1))
                elif active and level is not None and len(m.group(1)) <= level:
                    active = False
        if line.startswith("|") and not in_code:
            cells = [clean(c).replace("\\|", "|")
                     for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]
            if header is None:
                header = cells
            elif not all(re.fullmatch(r":?-+:?", c) for c in cells):
                rows.append(cells)
            continue
        if header is not None and active:
            out.append((header, rows))
        header, rows = None, []
    return out


def to_float(text):
    return float(text.replace(",", "").replace("\u2009", "").replace("\u202f", "")
                 .replace("−", "-"))


def agrees(doc, cell):
    d, c = to_float(doc), to_float(cell)
    mantissa = re.split(r"[eE]", doc)[0]
    if re.search(r"[eE]", doc):
        digits = len(re.sub(r"\D", "", mantissa).lstrip("0")) or 1
        if c == 0:
            return d == 0
        return float(f"{c:.{digits - 1}e}") == d
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    return math.isclose(round(c, decimals), d, rel_tol=1e-12, abs_tol=10 ** -(decimals + 6))


def resolve(root, spec):
    """The cell text a marker names, or an error message."""
    parts = [p.strip().replace("\\|", "|") for p in re.split(r"(?<!\\)\|", spec)]
    if len(parts) not in (3, 4):
        return None, f"marker needs PATH | ROW | COLUMN: {spec!r}"
    path, _, anchor = parts[0].partition("#")
    full = os.path.join(root, path)
    if not os.path.exists(full):
        return None, f"source {path} does not exist"
    keys = [k.strip() for k in parts[1].split("&")]
    n = 1
    if len(parts) == 4:
        m = re.fullmatch(r"n=(\d+)", parts[3])
        if not m:
            return None, f"fourth field must be n=K: {parts[3]!r}"
        n = int(m.group(1))
    found = []
    for header, rows in tables(full, anchor or None):
        if parts[2] not in header:
            continue
        col = header.index(parts[2])
        for row in rows:
            if row[: len(keys)] == keys and col < len(row):
                found.append(row[col])
    if len(found) != 1:
        return None, (f"{len(found)} cells match row {parts[1]!r}, column {parts[2]!r} in {parts[0]}"
                      " (need exactly one)")
    numbers = CELL_NUMBER.findall(found[0])
    if len(numbers) < n:
        return None, f"cell {found[0]!r} of {parts[0]} has no number {n}"
    return numbers[n - 1], None


def check_markers(root, path, errors):
    text = open(path, encoding="utf-8").read()
    count = 0
    in_code = False
    for lineno, line in enumerate(text.split("\n"), 1):
        if line.startswith("```"):
            in_code = not in_code
        if in_code:
            continue  # an example of the syntax, not a quoted number
        for m in MARKER.finditer(line):
            if line[: m.start()].count("`") % 2:
                continue  # inside inline code
            count += 1
            where = f"{os.path.relpath(path, root)}:{lineno}"
            before = MARKER.sub("", line[: m.start()])
            q = NUMBER_BEFORE.search(before)
            if not q:
                errors.append(f"{where}: no number right before the marker <!-- from: {m.group(1)} -->")
                continue
            value, error = resolve(root, m.group(1))
            if error:
                errors.append(f"{where}: {error}")
            elif not agrees(q.group("num"), value):
                errors.append(f"{where}: says {q.group('num')}, its source says {value} "
                              f"({m.group(1)})")
    return count


def step_files(root):
    """The results files scripts/reproduce.sh names, by step: {file: step}."""
    script = open(os.path.join(root, "scripts", "reproduce.sh"), encoding="utf-8").read()
    block = re.search(r"^STEPS=\((.*?)^\)", script, re.S | re.M)
    files = {}
    for line in re.findall(r'"([^"]*)"', block.group(1) if block else ""):
        name, _group, *names = line.split()
        for f in names:
            files[f] = name
    return files


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", default=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    root = parser.parse_args(argv).root
    errors = []
    docs = [os.path.join(root, "README.md")] + sorted(glob.glob(os.path.join(root, "docs", "*.md")))
    results = sorted(glob.glob(os.path.join(root, "docs", "results", "*.md")))
    markers = sum(check_markers(root, p, errors) for p in docs + results)
    producers = step_files(root)
    for path in results:
        name = os.path.basename(path)
        if name == "README.md":
            continue
        text = open(path, encoding="utf-8").read()
        if name not in producers:
            errors.append(f"docs/results/{name}: no step of scripts/reproduce.sh names it")
        elif producers[name] == "prose":
            if not MARKER.search(text):
                errors.append(f"docs/results/{name}: a prose page without any from: marker")
            continue
        if not COMMAND.search(text):
            errors.append(f"docs/results/{name}: does not name the command that produced it")
        if not REVISION.search(text):
            errors.append(f"docs/results/{name}: no revision (a line 'revision: <git hash>')")
    for e in errors:
        print(e)
    print(f"{markers} quoted numbers checked in {len(docs) + len(results)} files, "
          f"{len(results)} results files, {len(errors)} problems")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
