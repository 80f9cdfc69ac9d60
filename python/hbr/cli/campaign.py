"""``hbr campaign run|resume|status|report``: Monte Carlo campaigns into a resumable store
(:mod:`hbr.campaign`; docs/campaign.md)."""

from __future__ import annotations

import sys
import time


def _engine_args(p) -> None:
    p.add_argument("--workers", type=int, default=1, help="worker processes (default 1: this process)")
    p.add_argument("--engine", choices=("local", "dask"), default="local", help="local pool (default) | dask")
    p.add_argument("--scheduler", help="address of a running Dask scheduler (implies --engine dask)")
    bar = p.add_mutually_exclusive_group()
    bar.add_argument(
        "--progress", dest="progress", action="store_true", default=None, help="always show the bar"
    )
    bar.add_argument("--no-progress", dest="progress", action="store_false", help="never show the bar")


def add_parser(sub) -> None:
    p = sub.add_parser("campaign", help="Monte Carlo campaigns: run, resume, status, report")
    csub = p.add_subparsers(dest="campaign_command", metavar="ACTION", required=True)

    r = csub.add_parser("run", help="start a campaign in a new store")
    r.add_argument("spec", nargs="?", help="campaign TOML (default: the paper's case, new roughness per run)")
    r.add_argument("--out", required=True, help="store directory (new or empty)")
    r.add_argument("--runs", type=int, help="number of runs (overrides the spec; default 100 without one)")
    r.add_argument("--seed", type=int, help="master seed (overrides the spec; default 0 without one)")
    r.add_argument("--chunk", type=int, help="runs per stored chunk (at most)")
    r.add_argument("--road-model", help="rigid | full | reduced (overrides the spec's base scenario)")
    r.add_argument("--traffic", action="store_true", help="add a random stream behind the bus, in its lane")
    r.add_argument("--keep-histories", action="store_true", default=None, help="store time histories (npz)")
    _engine_args(r)
    r.set_defaults(func=run)

    s = csub.add_parser("resume", help="continue a stored campaign (after a crash, or with more runs)")
    s.add_argument("out", help="store directory")
    s.add_argument("--runs", type=int, help="extend the campaign to this many runs")
    _engine_args(s)
    s.set_defaults(func=resume)

    t = csub.add_parser("status", help="how far a stored campaign is")
    t.add_argument("out", help="store directory")
    t.set_defaults(func=status)

    m = csub.add_parser("report", help="Markdown report with figures (DIR/report/report.md)")
    m.add_argument("out", help="store directory")
    m.add_argument("--to", help="report directory (default DIR/report)")
    m.set_defaults(func=report)


def _campaign(args):
    from hbr.campaign import Campaign
    from hbr.scenario import Scenario

    overrides = {
        "runs": args.runs,
        "seed": args.seed,
        "chunk": args.chunk,
        "keep_histories": args.keep_histories,
    }
    if args.spec:
        camp = Campaign.from_toml(args.spec, **overrides)
    else:
        camp = Campaign(
            Scenario(),
            runs=100 if args.runs is None else args.runs,
            seed=0 if args.seed is None else args.seed,
        )
        camp = _replace(camp, chunk=args.chunk, keep_histories=args.keep_histories)
    if args.road_model is not None:
        camp = _replace(camp, base=camp.base.with_overrides(road_model=args.road_model))
    if args.traffic and camp.traffic is None:
        from hbr.traffic import TrafficStream

        camp = _replace(camp, traffic=TrafficStream())
    return camp


def _replace(camp, **changes):
    from dataclasses import replace

    return replace(camp, **{k: v for k, v in changes.items() if v is not None})


def _engine(args) -> dict[str, object]:
    """The engine keywords of run and resume, from the options :func:`_engine_args` adds."""
    return {
        "engine": "dask" if args.scheduler else args.engine,
        "workers": args.workers,
        "scheduler": args.scheduler,
        "progress": args.progress,
    }


def _guarded(verb: str, out: str, call) -> int:
    """Run ``call()`` (a campaign run or resume) and say how far the campaign is and how long it took;
    a campaign stopped by its errors or by Ctrl-C ends with a message, not a traceback (what is stored
    stays stored). Exit code 0 when every run is stored, 1 when some are missing or it stopped, 130 on
    Ctrl-C."""
    from hbr.campaign import CampaignError, status

    t0 = time.perf_counter()
    try:
        st = call()
    except CampaignError as exc:
        print(f"hbr campaign {verb}: stopped: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        try:
            where = status(out).text()
        except ValueError:
            where = f"{out}: nothing stored"
        print(
            f"\nhbr campaign {verb}: interrupted; {where}; continue with hbr campaign resume {out}",
            file=sys.stderr,
        )
        return 130
    print(f"hbr campaign {verb}: {st.text()} ({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return 0 if st.missing == 0 else 1


def run(args) -> int:
    from hbr.campaign import run as run_campaign

    camp = _campaign(args)
    how = _engine(args)
    print(
        f"hbr campaign run: {camp.runs} runs, master seed {camp.seed}, road model {camp.base.road_model!r}, "
        f"varying {', '.join(camp.vary) or 'the roughness only'}"
        + (", with traffic" if camp.traffic is not None else "")
        + f"; engine {how['engine']}, {args.workers} worker(s) -> {args.out}",
        file=sys.stderr,
    )
    return _guarded("run", args.out, lambda: run_campaign(camp, args.out, **how))


def resume(args) -> int:
    from hbr.campaign import resume as resume_campaign

    return _guarded("resume", args.out, lambda: resume_campaign(args.out, runs=args.runs, **_engine(args)))


def status(args) -> int:
    from hbr.campaign import Store
    from hbr.campaign import status as campaign_status

    st = campaign_status(args.out)
    print(st.text())
    for run, err in Store(args.out).failures()[:10]:
        print(f"  run {run} failed: {err}")
    return 0


def report(args) -> int:
    from hbr.campaign.report import write_report

    path = write_report(args.out, args.to)
    print(f"hbr campaign report: wrote {path}", file=sys.stderr)
    return 0
