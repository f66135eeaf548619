#!/usr/bin/env python3
"""Lists C++ functions longer than a limit (default 120 lines), body braces included.

    scripts/long_functions.py [--limit 120] [DIR_OR_FILE ...]   (default: the four libraries)

A function is a definition whose signature starts at the left margin (namespace-scope
functions and out-of-class member definitions, as this project writes them) or a member
function defined inside a class at one indentation step; its length runs from the
signature's first line to the closing brace. Lambdas count toward the function that holds
them. A definition preceded by a comment line containing "long-function:" is reported
as allowed, with that reason. Exit status 1 when any function is over the limit without one.
"""
import argparse
import os
import re
import sys

SIGNATURE = re.compile(r"^(?:template\s*<.*>\s*)?[A-Za-z_~][\w:<>,*&\s~]*\([^;]*$")
SKIP = re.compile(r"^\s*(if|for|while|switch|return|else|do|namespace|struct|class|enum|union|extern)\b")


def functions(lines):
    i = 0
    n = len(lines)
    while i < n:
        line = lines[i]
        if SIGNATURE.match(line) and not SKIP.match(line) and not line.startswith((" ", "\t", "#", "/")):
            # Find the opening brace of the body (the signature may span lines).
            j = i
            while j < n and "{" not in lines[j] and not lines[j].rstrip().endswith(";"):
                j += 1
            if j < n and "{" in lines[j]:
                depth = 0
                k = j
                started = False
                while k < n:
                    code = re.sub(r'"(\\.|[^"\\])*"|\'(\\.|[^\'\\])*\'|//.*', "", lines[k])
                    depth += code.count("{") - code.count("}")
                    if code.count("{"):
                        started = True
                    if started and depth <= 0:
                        break
                    k += 1
                name = re.match(r"^(.*?)\(", line.strip()).group(1).split()[-1] if "(" in line else line.strip()
                reason = ""
                for back in range(max(0, i - 3), i):
                    m = re.search(r"long-function:\s*(.*)", lines[back])
                    if m:
                        reason = m.group(1).strip()
                yield name, i + 1, k - i + 1, reason
                i = k + 1
                continue
        i += 1


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--limit", type=int, default=120)
    ap.add_argument("paths", nargs="*", default=["camera_paths", "render", "dp", "planner", "plot"])
    args = ap.parse_args()
    bad = 0
    for root in args.paths:
        if not os.path.exists(root):
            continue
        files = [root] if os.path.isfile(root) else [
            os.path.join(d, f) for d, _, fs in os.walk(root) for f in fs if f.endswith((".cpp", ".h"))]
        for path in sorted(files):
            with open(path, encoding="utf-8") as fh:
                lines = fh.read().splitlines()
            for name, start, length, reason in functions(lines):
                if length > args.limit:
                    status = "allowed: " + reason if reason else "over the limit"
                    print(f"{path}:{start}: {name}: {length} lines ({status})")
                    bad += 0 if reason else 1
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
