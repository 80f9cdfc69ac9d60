"""``hbr roughness``: generate ISO 8608 road profiles, classify and plot profile files, their IRI."""

from __future__ import annotations

import argparse
import json


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "roughness",
        help="generate, classify and plot road profiles (ISO 8608, IRI)",
        description="Road-surface roughness: ISO 8608 random profiles, PSD class, IRI, figures. "
        "Profile files are CSV: x, z[, z_right] in metres (header and '#' comments optional).",
    )
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])
    sub = p.add_subparsers(dest="roughness_command", metavar="ACTION")

    g = sub.add_parser("generate", help="synthesise a random profile and write it to CSV")
    src = g.add_mutually_exclusive_group()
    src.add_argument("--class", dest="road_class", default=None, help="ISO 8608 class A..H (default B)")
    src.add_argument("--gd-n0", type=float, default=None, help="custom Gd(n0) in m^3 instead of a class")
    g.add_argument("--waviness", type=float, default=2.0, help="PSD exponent w (default 2)")
    g.add_argument("--length", type=float, default=100.0, help="profile length in m (default 100)")
    g.add_argument("--dx", type=float, default=0.05, help="sample spacing in m (default 0.05)")
    g.add_argument("--seed", type=int, default=None, help="random seed (default: fresh, printed)")
    g.add_argument("--tracks", type=int, default=2, help="1 or 2 wheel tracks (default 2)")
    g.add_argument("--method", default="fit", help="fit (default) or sine")
    g.add_argument("--track-model", default="coherent", help="coherent (default), independent, identical")
    g.add_argument("--track-distance", type=float, default=1.8, help="distance of the tracks in m (1.8)")
    g.add_argument("--contact-length", type=float, default=None, help="tyre enveloping length in m (off)")
    g.add_argument("--n-min", type=float, default=0.011, help="lowest spatial frequency, cycles/m")
    g.add_argument("--n-max", type=float, default=2.83, help="highest spatial frequency, cycles/m")
    g.add_argument("--n-waves", type=int, default=1000, help="number of sine waves (method sine)")
    g.add_argument("--out", required=True, help="CSV file to write")
    g.set_defaults(func=_generate)

    c = _profile_file_action(sub, "classify", "ISO 8608 class of a profile file (PSD fit)", _classify)
    c.add_argument("--json", action="store_true", help="print the result as JSON")
    pl = _profile_file_action(
        sub, "plot", "plot a profile file and its PSD against the class bands (PNG)", _plot
    )
    pl.add_argument("--out", required=True, help="image file to write (.png, .pdf, .svg)")
    i = _profile_file_action(sub, "iri", "International Roughness Index of a profile file (m/km)", _iri)
    i.add_argument("--json", action="store_true", help="print the result as JSON")


def _profile_file_action(sub, name: str, what: str, func):
    """A subcommand that reads one profile file (resampled to ``--dx`` m if its x is irregular)."""
    p = sub.add_parser(name, help=what)
    p.add_argument("path", help="profile CSV")
    p.add_argument("--dx", type=float, default=None, help="resample to this spacing (m) if x is irregular")
    p.set_defaults(func=func)
    return p


def _generate(args: argparse.Namespace) -> int:
    from hbr import roughness

    road_class = None if args.gd_n0 is not None else (args.road_class or "B")
    p = roughness.iso8608(
        road_class,
        args.length,
        args.dx,
        seed=args.seed,
        tracks=args.tracks,
        method=args.method,
        gd_n0=args.gd_n0,
        waviness=args.waviness,
        band=(args.n_min, args.n_max),
        track_model=args.track_model,
        track_distance=args.track_distance,
        contact_length=args.contact_length,
        n_waves=args.n_waves,
    )
    path = p.to_csv(args.out)
    rms = ", ".join(f"{v * 1e3:.3f}" for v in p.z.std(axis=1))
    print(
        f"wrote {path}: {p.tracks} track(s) x {p.x.size} samples, class {p.road_class or 'custom'}, "
        f"Gd(n0) = {p.gd_n0 * 1e6:g}e-6 m^3, method {p.method}, seed {p.seed}, r.m.s. {rms} mm"
    )
    return 0


def _classify(args: argparse.Namespace) -> int:
    from hbr import roughness

    res = roughness.classify(roughness.load_profile(args.path, dx=args.dx))
    if args.json:
        print(json.dumps(res.summary(), indent=2))
        return 0
    lo, hi = (v * 1e6 for v in res.class_range)
    per = ", ".join(f"{v * 1e6:.4g}" for v in res.gd_n0_tracks)
    print(
        f"ISO 8608 class {res.road_class}: Gd(n0) = {res.gd_n0 * 1e6:.4g}e-6 m^3 (w = 2; class range "
        f"{lo:g}..{hi:g}e-6 m^3; per track {per})"
    )
    print(f"free fit: Gd(n0) = {res.gd_n0_fit * 1e6:.4g}e-6 m^3, w = {res.waviness_fit:.3f}")
    return 0


def _plot(args: argparse.Namespace) -> int:
    from hbr import roughness

    roughness.plot(roughness.load_profile(args.path, dx=args.dx), path=args.out)
    print(f"wrote {args.out}")
    return 0


def _iri(args: argparse.Namespace) -> int:
    from hbr import roughness

    p = roughness.load_profile(args.path, dx=args.dx)
    values = roughness.iri(p)
    names = ["left", "right"] if p.tracks == 2 else ["z"]
    if args.json:
        out = {
            "iri_m_per_km": dict(zip(names, map(float, values), strict=True)),
            "length_m": float(p.x[-1] - p.x[0]),
            "dx_m": float(p.dx),
        }
        print(json.dumps(out, indent=2))
        return 0
    print(", ".join(f"IRI {n} = {v:.3f} m/km" for n, v in zip(names, values, strict=True)))
    return 0
