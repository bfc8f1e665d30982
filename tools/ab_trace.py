#!/usr/bin/env python3
"""Ray-rate benches of two builds, alternated run by run (docs/PERFORMANCE.md, issue #29).

    python3 tools/ab_trace.py OLD_TRACE_BIN NEW_TRACE_BIN [runs] [filter]

Each binary is a built `core/benches/trace.rs` (`cargo bench -p photonfarm-core --bench trace
--no-run` prints its path). Prints divan's *fastest* sample per run and bench: on a machine
whose speed moves within minutes it is the least disturbed figure.
"""
import re
import subprocess
import sys


def fastest(binary, filt):
    out = subprocess.run([binary, "--bench", filt], capture_output=True, text=True, check=True).stdout
    path, rows = [], {}
    for line in out.splitlines():
        m = re.match(r"^([│ ]*)[├╰]─ (\S+)\s*(.*)", line)
        if not m:
            continue
        path = path[: len(m.group(1)) // 3] + [m.group(2)]
        cols = m.group(3).split("│")
        if len(cols) >= 3 and cols[0].strip():
            rows["/".join(path)] = cols[0].strip()
    return rows


def main():
    old, new = sys.argv[1], sys.argv[2]
    runs = int(sys.argv[3]) if len(sys.argv) > 3 else 3
    filt = sys.argv[4] if len(sys.argv) > 4 else "cornell"
    res = {}
    for _ in range(runs):
        for tag, binary in (("old", old), ("new", new)):
            for name, t in fastest(binary, filt).items():
                res.setdefault(name, {}).setdefault(tag, []).append(t)
    for name, v in res.items():
        print(f"{name:40s} old {', '.join(v.get('old', []))}  |  new {', '.join(v.get('new', []))}")


if __name__ == "__main__":
    main()
