"""Compares the summary.json of a Linux run and of the same run under Wine (win64 binaries).

Every number except the wall time must agree within 1e-12 relative (the strings exactly),
except in the city range to depletion (below); prints, per run, whether the two are bitwise
equal and the largest relative difference.

The city run is 56 000 s long, and Wine's msvcrt rounds a few exp/pow/trigonometric results
an ulp differently from glibc (the first difference, 1 ulp of the distance, is at 13 s). One
WLTC stays bitwise equal, but over the city run the model's discrete decisions (located
stops, PID rest at standstill, the voltage-limit switch) turn ulp differences into
step-sized ones: on Linux alone, vehicle.m = 657 nudged by one ulp moves the range by
4.4e-6 relative and the depletion by one 0.1 s step, exactly as Wine does, and the inverter
energy by 0.8 Wh (Wine: 1.8 Wh). So the city summary is held to that sensitivity instead:
distances and times 1e-5 relative, energies within 2e-4 of the OCV energy (4 Wh of 20 kWh),
the consumption 2e-4 relative, the energy-balance residual 1e-7 absolute, and the state of
charge (soc_min, soc_max: the charge drawn as a share of the capacity) within the same 2e-4
share, absolute (Wine: 1.0e-4, the depletion one step apart).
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


def city_tolerance(key, linux):
    """(relative, absolute) allowed difference of a field of the city run (see above)."""
    if key.startswith("energy_kwh.") or key in ("ocv_energy_kwh", "nominal_energy_kwh"):
        return 0.0, 2e-4 * linux["ocv_energy_kwh"]
    if key == "consumption_wh_per_km":
        return 2e-4, 0.0
    if key == "energy_balance_residual":
        return 0.0, 1e-7
    if key in ("soc_min", "soc_max"):
        return 0.0, 2e-4
    return 1e-5, 0.0


def compare(linux_dir: Path, wine_dir: Path) -> bool:
    linux = dict(leaves(json.loads((linux_dir / "summary.json").read_text())))
    wine = dict(leaves(json.loads((wine_dir / "summary.json").read_text())))
    city = linux.get("procedure") == "city"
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
                rel_tol, abs_tol = city_tolerance(key, linux) if city else (TOLERANCE, 0.0)
                allowed = max(rel_tol * max(abs(a), abs(b)), abs_tol)
                if abs(a - b) > allowed:
                    ok = False
                    print(f"  {key}: Linux {a!r}, Wine {b!r} (difference {abs(a - b):.3e} > {allowed:.3e})")
                elif city:
                    print(f"  {key}: Linux {a!r}, Wine {b!r} (relative {rel:.3e})")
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
