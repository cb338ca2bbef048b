#!/usr/bin/env python3
"""Lists the longest functions (and lambdas-with-bodies at namespace level) in src/.

A crude brace counter, good enough for this code base's style: a body opens with a line ending in
'{' at namespace level (namespace blocks themselves are not counted) and closes at its matching
brace. Strings and comments holding braces are rare here and ignored with them.
Usage: scripts/function-lengths.py [N] [paths...]  (default: the 15 longest in src/)
"""
import re
import sys
from pathlib import Path


def strip(line):
    line = re.sub(r'"(\\.|[^"\\])*"', '""', line)
    line = re.sub(r"'(\\.|[^'\\])*'", "''", line)
    return line.split("//")[0]


def functions(path):
    out = []
    depth_ns = 0          # namespace / extern / class-level nesting (not function bodies)
    stack = []            # kinds of open braces: 'ns' or 'fn' or 'in'
    start = None
    name = None
    text = Path(path).read_text(errors="replace").splitlines()
    for no, raw in enumerate(text, 1):
        line = strip(raw)
        for ch_i, ch in enumerate(line):
            if ch == "{":
                head = line[:ch_i]
                in_fn = "fn" in stack
                if in_fn:
                    stack.append("in")
                elif re.search(r"\b(namespace|class|struct|enum|union)\b", head) or head.strip().startswith("extern"):
                    stack.append("ns")
                elif re.search(r"\)\s*(const|override|noexcept|final|->[^{]*|:[^{]*)*\s*$", head) or head.strip() == "" and start is None and name:
                    stack.append("fn")
                    start = no
                    name = raw.strip()[:90]
                elif re.search(r"\)", head) or re.search(r"^\s*[:,]", head):
                    stack.append("fn")
                    start = no
                    name = raw.strip()[:90]
                else:
                    stack.append("ns")
            elif ch == "}":
                if not stack:
                    continue
                kind = stack.pop()
                if kind == "fn":
                    out.append((no - start + 1, f"{path}:{start}", name))
                    start = None
        if start is None and line.strip().endswith(")"):
            name = raw.strip()[:90]
    return out


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 and sys.argv[1].isdigit() else 15
    paths = [p for p in sys.argv[1:] if not p.isdigit()] or ["src"]
    files = []
    for p in paths:
        pp = Path(p)
        files += sorted(pp.rglob("*.cpp")) + sorted(pp.rglob("*.hpp")) if pp.is_dir() else [pp]
    allf = []
    for f in files:
        allf += functions(str(f))
    allf.sort(reverse=True)
    for length, where, name in allf[:n]:
        print(f"{length:5d}  {where}  {name}")


if __name__ == "__main__":
    main()
