"""Compares the summary.json of a Linux run and of the same run under Wine (win64 binaries).

Every number except the wall time must agree within 1e-12 relative (the strings exactly);
prints, per run, whether the two are bitwise equal and the largest relative difference.
Usage: compare_summaries.py LINUX_DIR WINE_DIR [LINUX_DIR WINE_DIR ...]
"""

import json
import sys
from pathlib import Path

TOLERANCE = 1e-12
IGNORED = {"wall_time_s"}


def leaves(value, prefix=""):
    if isinstance(value, dict):
        for key, item in value.items():
            if key not in IGNORED:
                yield from leaves(item, f"{prefix}{key}.")
    else:
        yield prefix.rstrip("."), value


def compare(linux_dir: Path, wine_dir: Path) -> bool:
    linux = dict(leaves(json.loads((linux_dir / "summary.json").read_text())))
    wine = dict(leaves(json.loads((wine_dir / "summary.json").read_text())))
    ok = linux.keys() == wine.keys()
    if not ok:
        print(f"  fields differ: {sorted(linux.keys() ^ wine.keys())}")
    worst, worst_key, differing = 0.0, None, []
    for key in sorted(linux.keys() & wine.keys()):
        a, b = linux[key], wine[key]
        if isinstance(a, (int, float)) and not isinstance(a, bool) and isinstance(b, (int, float)):
            if a != b:
                differing.append(key)
                rel = abs(a - b) / max(abs(a), abs(b))
                if rel > worst:
                    worst, worst_key = rel, key
                if rel > TOLERANCE:
                    ok = False
                    print(f"  {key}: Linux {a!r}, Wine {b!r} (relative {rel:.3e} > {TOLERANCE:g})")
        elif a != b:
            ok = False
            print(f"  {key}: Linux {a!r}, Wine {b!r}")
    name = linux_dir.name
    if not differing:
        print(f"{name}: Linux and Wine summaries bitwise equal ({len(linux)} fields, range {linux.get('range_km')} km)")
    else:
        print(
            f"{name}: {len(differing)} of {len(linux)} fields differ, largest relative difference "
            f"{worst:.3e} ({worst_key}); range Linux {linux.get('range_km')!r}, Wine {wine.get('range_km')!r}"
        )
    return ok


def main(args):
    if len(args) < 2 or len(args) % 2:
        sys.exit(__doc__)
    ok = all([compare(Path(a), Path(b)) for a, b in zip(args[::2], args[1::2])])
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main(sys.argv[1:])
