#!/usr/bin/env python3
"""The README's `grainflow run` section against the program (ctest readme).

    python3 tests/readme_run.py path/to/grainflow [path/to/README.md]

Runs every `./build/grainflow run ...` example of the section "Running one
simulation without the service" (but --help) and checks that every key the
section's paragraph on the output names in backticks is in the output, at
any depth; the keys it names for `--snapshots` are looked for in a short run
with --snapshots. Then checks that a bad option is one line on stderr and
exit status 2, as the paragraph says. About 3 s.
"""
import json
import os
import re
import shlex
import subprocess
import sys
import tempfile

SECTION = "## Running one simulation without the service"


def section(readme):
    text = open(readme, encoding="utf-8").read()
    start = text.index(SECTION)
    end = text.find("\n## ", start + len(SECTION))
    return text[start:end if end >= 0 else len(text)]


def keys_of(value, into):
    if isinstance(value, dict):
        for k, v in value.items():
            into.add(k)
            keys_of(v, into)
    elif isinstance(value, list):
        for v in value:
            keys_of(v, into)
    return into


def run(binary, args):
    # In a directory of its own: an example's --out DIR lands there.
    with tempfile.TemporaryDirectory() as cwd:
        p = subprocess.run([binary] + args, capture_output=True, text=True, timeout=120, cwd=cwd)
    if p.returncode != 0:
        sys.exit(f"readme: grainflow {' '.join(args)} exited with {p.returncode}: {p.stderr.strip()}")
    return json.loads(p.stdout)


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    binary = os.path.abspath(sys.argv[1])
    readme = sys.argv[2] if len(sys.argv) > 2 else os.path.join(os.path.dirname(__file__), "..", "README.md")
    text = section(readme)

    examples = []
    for line in re.findall(r"^\./build/grainflow (run[^\n]*)$", text, re.M):
        args = shlex.split(line.split("#")[0])
        # A shell redirection of stdout is the example's business, not the program's.
        if ">" in args:
            args = args[: args.index(">")]
        if "--help" not in args:
            examples.append(args)
    if not examples:
        sys.exit("readme: no `./build/grainflow run` example in the section")

    paragraph = re.search(r"^`grainflow run` prints.*?(?:\n\n|\Z)", text, re.M | re.S)
    if not paragraph:
        sys.exit("readme: no paragraph starting with `grainflow run` prints")
    paragraph = paragraph.group(0)
    named = {t for t in re.findall(r"`([^`]+)`", paragraph) if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", t)}
    if len(named) < 5:
        sys.exit(f"readme: only {sorted(named)} named in the paragraph; the pattern no longer fits the README")

    found = set()
    for args in examples:
        print("readme: grainflow " + " ".join(args), file=sys.stderr)
        found |= keys_of(run(binary, args), set())
    if "--snapshots" in paragraph:
        found |= keys_of(run(binary, ["run", "--snapshots", "--periods-transient", "1", "--periods-measure", "1"]), set())
    missing = sorted(named - found)
    if missing:
        sys.exit(f"readme: the README names {missing}, which `grainflow run` does not print")

    p = subprocess.run([binary, "run", "--no-such-option", "1"], capture_output=True, text=True, timeout=30)
    lines = p.stderr.strip().splitlines()
    if p.returncode != 2 or len(lines) != 1:
        sys.exit(f"readme: a bad option gave exit status {p.returncode} and {len(lines)} lines on stderr, not 2 and one")
    print(f"readme: {len(named)} keys named, all printed: {' '.join(sorted(named))}")


if __name__ == "__main__":
    main()
