#!/usr/bin/env python3
"""Compare two fizzy output folders number for number, wall-clock figures aside.

    /usr/bin/python3 scripts/compare_runs.py BEFORE AFTER [--allow-format]

Used to show that a refactor changed no result (docs/architecture.md, "Checking a
refactor"): run the same command (e.g. `fizzy reproduce --budget quick --seed 0`) from the
old and the new commit, then compare the two folders.

- JSON files: every value compared exactly; keys that are timings (wall, seconds, elapsed,
  rates) are skipped, and the folders' own paths are normalised. A key present on one
  side only is a format change.
- CSV files: the columns both files have, by name, compared cell by cell as text (timing
  columns skipped); columns added or removed are a format change.
- Other files (figures, Markdown reports written from the JSON beside them): bytes; a
  difference is listed but is not a failure, since a figure can change legitimately (it
  draws timings, or its drawing changed).

Exit status 0 when no value differs (format changes allowed with --allow-format, else 1),
1 when a value differs or a file is missing from AFTER, 2 on bad input.
"""
import argparse
import csv
import json
import os
import re
import sys

TIMING = re.compile(r"(wall|seconds|_s$|elapsed|per_s|timestamp)", re.I)


def compare_json(x, y, path, out, roots):
    if isinstance(x, dict) and isinstance(y, dict):
        for k in sorted(set(x) | set(y)):
            if TIMING.search(k):
                continue
            if k not in x:
                out["format"].append(f"{path}.{k} added")
            elif k not in y:
                out["format"].append(f"{path}.{k} removed")
            else:
                compare_json(x[k], y[k], f"{path}.{k}", out, roots)
    elif isinstance(x, list) and isinstance(y, list) and len(x) == len(y):
        for i, (p, q) in enumerate(zip(x, y)):
            compare_json(p, q, f"{path}[{i}]", out, roots)
    else:
        if isinstance(x, str) and isinstance(y, str):
            x, y = x.replace(roots[0], "<folder>"), y.replace(roots[1], "<folder>")
        if x != y:
            out["values"].append(f"{path or '.'}: {x!r} -> {y!r}")


def compare_csv(a, b, out):
    with open(a, newline="") as f:
        r = list(csv.reader(f))
    with open(b, newline="") as f:
        s = list(csv.reader(f))
    if not r or not s:
        if r != s:
            out["values"].append("one file is empty")
        return
    if r[0] != s[0]:
        added = [h for h in s[0] if h not in r[0]]
        removed = [h for h in r[0] if h not in s[0]]
        out["format"].append(f"columns added {added}, removed {removed}")
    shared = [(i, s[0].index(h)) for i, h in enumerate(r[0]) if h in s[0] and not TIMING.search(h)]
    if len(r) != len(s):
        out["values"].append(f"{len(r) - 1} rows -> {len(s) - 1} rows")
        return
    for n, (u, v) in enumerate(zip(r[1:], s[1:]), 1):
        for i, j in shared:
            if u[i] != v[j]:
                out["values"].append(f"row {n} {r[0][i]}: {u[i]} -> {v[j]}")


def files_under(root):
    found = set()
    for d, _, names in os.walk(root):
        for n in names:
            if not n.endswith((".lock", ".log", ".tmp")):
                found.add(os.path.relpath(os.path.join(d, n), root))
    return found


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--allow-format", action="store_true", help="format changes alone exit 0")
    args = ap.parse_args(argv)
    for d in (args.before, args.after):
        if not os.path.isdir(d):
            print(f"compare_runs: '{d}' is not a folder", file=sys.stderr)
            return 2
    roots = (os.path.abspath(args.before), os.path.abspath(args.after))
    a, b = files_under(args.before), files_under(args.after)
    identical, values, formats, others = 0, [], [], []
    for rel in sorted(a - b):
        values.append(f"{rel}: only in {args.before}")
    for rel in sorted(b - a):
        formats.append(f"{rel}: only in {args.after}")
    for rel in sorted(a & b):
        p, q = os.path.join(args.before, rel), os.path.join(args.after, rel)
        out = {"values": [], "format": []}
        try:
            if rel.endswith(".json"):
                with open(p) as f, open(q) as g:
                    compare_json(json.load(f), json.load(g), "", out, roots)
            elif rel.endswith(".csv"):
                compare_csv(p, q, out)
            else:
                with open(p, "rb") as f, open(q, "rb") as g:
                    if f.read() != g.read():
                        others.append(f"{rel}: bytes differ")
                    else:
                        identical += 1
                continue
        except (ValueError, OSError) as e:
            print(f"compare_runs: cannot read '{rel}': {e}", file=sys.stderr)
            return 2
        values += [f"{rel}: {line}" for line in out["values"]]
        formats += [f"{rel}: {line}" for line in out["format"]]
        if not out["values"]:
            identical += 1
    print(f"{len(a & b)} files in both, {identical} with identical values")
    for title, lines in (("values differ", values), ("format changes", formats), ("other files differ", others)):
        if lines:
            print(f"{title} ({len(lines)}):")
            print("\n".join(f"  {line}" for line in lines))
    if values:
        return 1
    return 0 if (args.allow_format or not formats) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
