"""hbr benchmark runner.

    python benches/run.py [--quick] [--only NAME ...] --json OUT

Every ``benches/bench_*.py`` module defines ``BENCHES = {NAME: function}``; each function takes
``quick: bool`` and returns a dict with at least ``value``, ``unit`` and ``meaning`` (plus any details).
A speed-up is peer time / hbr time, measured side by side in the same run (> 1: hbr is faster), as
medians of repeats. A peer that is not installed is reported with ``"missing": [...]`` and a null value,
never skipped silently. Benchmarks never decide the test suite's pass/fail.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import platform
import sys
import time
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from _common import read_bandwidth_gbps  # noqa: E402


def discover() -> dict[str, object]:
    benches: dict[str, object] = {}
    for path in sorted(HERE.glob("bench_*.py")):
        spec = importlib.util.spec_from_file_location(path.stem, path)
        module = importlib.util.module_from_spec(spec)
        assert spec.loader is not None
        spec.loader.exec_module(module)
        for name, fn in getattr(module, "BENCHES", {}).items():
            if name in benches:
                raise RuntimeError(f"benchmark {name!r} defined twice (second in {path.name})")
            benches[name] = fn
    return benches


def machine_info() -> dict[str, object]:
    import os

    try:
        import hbr

        hbr_version = hbr.build_info()
    except Exception as exc:  # the runner still reports the machine
        hbr_version = f"unavailable: {exc}"
    cpu = platform.processor() or platform.machine()
    # A virtual machine's model name ("AMD EPYC") hides the generation; family and model tell it
    # (AMD: family 23 is Zen 1/2, family 25 Zen 3/4), and hosts of one name differ ~2x in speed.
    ident: dict[str, str] = {}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            key = key.strip()
            if key in ("model name", "cpu family", "model") and key not in ident:
                ident[key] = value.strip()
            if not line.strip():
                break  # the first processor's block is enough
    except OSError:
        pass
    cpu = ident.get("model name", cpu)
    family = (
        f"family {ident['cpu family']} model {ident['model']}"
        if "cpu family" in ident and "model" in ident
        else ""
    )
    return {
        "cpu": cpu,
        "cpu_family_model": family,
        "cores": os.cpu_count(),
        "read_bandwidth_GBps": round(read_bandwidth_gbps(), 2),
        # Other jobs on the machine at the start (1, 5, 15 min averages): timings under load are noisy.
        "load_average": [round(v, 2) for v in os.getloadavg()],
        "python": platform.python_version(),
        "hbr": hbr_version,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="smaller sizes; whole run under 10 minutes")
    ap.add_argument("--only", nargs="+", metavar="NAME", help="run only these entries")
    ap.add_argument("--json", metavar="OUT", help="write results here (required unless --list)")
    ap.add_argument("--list", action="store_true", help="list entries and exit")
    args = ap.parse_args(argv)

    benches = discover()
    if args.list:
        print("\n".join(benches))
        return 0
    if not args.json:
        ap.error("--json OUT is required to run benchmarks (the results file); --list only names them")
    names = list(benches)
    if args.only:
        unknown = [n for n in args.only if n not in benches]
        if unknown:
            ap.error(f"unknown benchmark(s) {unknown}; available: {names}")
        names = args.only

    out = {"machine": machine_info(), "quick": args.quick, "results": {}}
    for name in names:
        print(f"[bench] {name} ...", flush=True)
        t0 = time.perf_counter()
        try:
            res = dict(benches[name](quick=args.quick))
        except Exception as exc:
            res = {
                "value": None,
                "error": f"{type(exc).__name__}: {exc}",
                "traceback": traceback.format_exc(),
            }
        res["wall_s"] = round(time.perf_counter() - t0, 3)
        out["results"][name] = res
        print(f"[bench] {name}: {res.get('value')} {res.get('unit', '')}  ({res['wall_s']} s)", flush=True)
        Path(args.json).write_text(json.dumps(out, indent=2, default=str))  # keep partial results
    Path(args.json).write_text(json.dumps(out, indent=2, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
