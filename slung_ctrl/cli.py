"""Command-line entry point ``slung-verify``: verify gain files, print and write the results.

::

    slung-verify GAINS.yaml [GAINS2.yaml | FOLDER ...] [--json OUT] [--junit OUT]
                 [--report DIR] [--quick] [--roa-budget SECONDS] [--seed N] [--timings] [--no-progress]
                 [--max-bytes N] [--certificate-out FILE] [--certificate FILE [--certificate-only]]
                 [--workers N | --scheduler ADDRESS]
    slung-verify synth GAINS.yaml -o TUNED.yaml [--quick] [--seed N] [--no-progress] ...

With ``--workers N`` (N > 1) or ``--scheduler ADDRESS`` (or ``$DASK_SCHEDULER_ADDRESS``) the
files are verified as tasks of a Dask cluster (:mod:`slung_ctrl.parallel`; a local cluster of
N processes, or the given scheduler's), longest first, one file per worker at a time; the last
N - 1 files' Monte-Carlo sample blocks are sub-tasks (:func:`slung_ctrl.parallel.file_plan`);
the outputs and exit code are those of the serial run, byte for byte.

Exit codes: 0 every required check passes, 1 a required check fails, 2 bad input or usage,
3 inconclusive or internal error. With several inputs the worst code wins, by the severity
2 > 3 > 1 > 0 (:func:`slung_ctrl.verify.output.worst_exit`). The README section
"slung-verify" documents the outputs.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import re
import sys
import time
import traceback
import warnings
from pathlib import Path

from . import __version__

__all__ = ["main", "build_parser", "expand_inputs", "report_folders"]

PROG = "slung-verify"
DEBUG_ENV = "SLUNG_DEBUG"
EXIT_INTERRUPTED = 130


def _nonneg_int(s: str) -> int:
    try:
        v = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {s!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {s!r}")
    return v


def _pos_int(s: str) -> int:
    v = _nonneg_int(s)
    if v == 0:
        raise argparse.ArgumentTypeError(f"expected an integer > 0, got {s!r}")
    return v


def _seconds(s: str) -> float:
    try:
        v = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds >= 0, got {s!r}") from None
    if not (v >= 0.0 and v < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a finite number of seconds >= 0, got {s!r}")
    return v


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``slung-verify``.

    Returns
    -------
    argparse.ArgumentParser
        The parser.
    """
    p = argparse.ArgumentParser(
        prog=PROG,
        description="Verify the cascade gains of a quadrotor with a cable-suspended load (Sreenath, Michael "
                    "& Kumar, ICRA 2013): linear margins, the propositions' gain conditions, a certified "
                    "region of attraction and a Monte-Carlo confirmation.",
        epilog="exit codes: 0 pass, 1 a required check fails, 2 bad input or usage, 3 inconclusive or "
               "internal error; with several inputs the worst by severity 2 > 3 > 1 > 0. "
               f"{DEBUG_ENV}=1 prints tracebacks and solver warnings. Gain synthesis: "
               f"`{PROG} synth GAINS.yaml -o TUNED.yaml` (see `{PROG} synth --help`).")
    p.add_argument("inputs", nargs="+", metavar="GAINS.yaml|FOLDER",
                   help="gain files; a folder stands for every *.yaml and *.yml file in it, sorted by name")
    p.add_argument("--json", metavar="OUT", type=Path, help="write the report(s) as JSON")
    p.add_argument("--junit", metavar="OUT", type=Path, help="write JUnit XML (one testsuite per gain file)")
    p.add_argument("--report", metavar="DIR", type=Path, help="write HTML/PDF reports into DIR")
    p.add_argument("--quick", action="store_true", help="fewer Monte-Carlo runs and a coarser region search")
    p.add_argument("--roa-budget", type=_seconds, metavar="SECONDS", default=None,
                   help="full mode: budget of the shell region certificate's search when the LDI's set misses "
                        "requirements.region, counted as work (cells) so the result is the same on any machine "
                        "(default 180; its re-check comes on top)")
    p.add_argument("--certificate-out", metavar="FILE", type=Path,
                   help="write the region proof (shell certificate and the gains file's sha256) as JSON "
                        "(one gains file; full mode)")
    p.add_argument("--certificate", metavar="FILE", type=Path,
                   help="re-check this region proof (from --certificate-out) instead of searching; one that does "
                        "not match the gains file or fails its re-check is reported, and the search runs")
    p.add_argument("--certificate-only", action="store_true",
                   help="with --certificate: never search; the given proof must hold (check roa.given_proof)")
    p.add_argument("--seed", type=_nonneg_int, metavar="N", help="Monte-Carlo seed (default: simulation.seed)")
    p.add_argument("--timings", action="store_true",
                   help="print the time of each stage and include timings in --json/--junit")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (there is none unless stderr is a TTY)")
    p.add_argument("--workers", type=_pos_int, metavar="N", default=1,
                   help="run the files, and the Monte-Carlo sample blocks of each, in parallel on a local Dask "
                        "cluster of N processes (the `cluster` extra); the results do not depend on N")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="send the work to the existing Dask scheduler at ADDRESS (tcp://host:port; default "
                        "$DASK_SCHEDULER_ADDRESS); its workers need slung-ctrl installed")
    p.add_argument("--max-bytes", type=_pos_int, metavar="N",
                   help="input size limit per gain file [bytes] (default 1 MiB, or $SLUNG_MAX_BYTES)")
    p.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    return p


def _err(line: str) -> None:
    """One line on stderr (newlines inside the message are folded)."""
    print(" ".join(str(line).split()), file=sys.stderr, flush=True)


def _debug() -> bool:
    return os.environ.get(DEBUG_ENV, "").strip().lower() not in ("", "0", "false", "no")


def expand_inputs(items: list[str]) -> list[tuple[str, str | None]]:
    """Command-line inputs -> ``(path, error)`` pairs; a folder expands to its *.yaml/*.yml files.

    Files are returned as given (a missing file is reported by the loader); folder entries
    are sorted by name and dot-files are skipped. An unreadable or empty folder yields
    ``(folder, message)``.

    Parameters
    ----------
    items : list of str
        The positional arguments (files or folders).

    Returns
    -------
    list of (str, str or None)
        The path of each input and an error message (None when there is none yet).
    """
    out: list[tuple[str, str | None]] = []
    for item in items:
        p = Path(item)
        if not p.is_dir():
            out.append((item, None))
            continue
        try:
            names = sorted(e.name for e in os.scandir(p)
                           if e.is_file() and not e.name.startswith(".")
                           and Path(e.name).suffix.lower() in (".yaml", ".yml"))
        except OSError as exc:
            out.append((item, f"{item}: cannot read the folder ({exc.__class__.__name__}: {exc.strerror or exc})."))
            continue
        if not names:
            out.append((item, f"{item}: the folder holds no *.yaml or *.yml file."))
        out.extend((str(p / n), None) for n in names)
    return out


def _check_output(opt: str, path: Path | None, *, folder: bool = False) -> str | None:
    """A usage error for an output path that cannot be written, else None (checked before any work).

    Missing parent folders are fine (they are created when the output is written, like
    ``--report``'s): the nearest existing ancestor must be a writable folder.
    """
    if path is None:
        return None
    if not folder and path.is_dir():
        return f"{path}: {opt} must name a file, got a folder."
    if folder and path.exists() and not path.is_dir():
        return f"{path}: {opt} must name a folder, got a file."
    ancestor = path.parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        return f"{path}: {opt}: '{ancestor}' is not a folder."
    if not os.access(ancestor, os.W_OK | os.X_OK):
        return f"{path}: {opt}: the folder '{ancestor}' is not writable."
    return None


def _verify(config, *, quick: bool, seed: int | None, progress, **options):
    """The verification pipeline (imported lazily: it pulls in cvxpy and python-control);
    ``options``: :func:`slung_ctrl.verify.checks.run`'s keywords set on the command line."""
    from .verify import checks

    return checks.run(config, quick=quick, seed=seed, progress=progress, **options)


def _run_options(args) -> dict:
    """Keywords of :func:`_verify` from the command line (only those given)."""
    out = {} if args.roa_budget is None else {"roa_budget": args.roa_budget}
    if getattr(args, "given_proof", None) is not None:
        out.update(certificate=args.given_proof, certificate_only=args.certificate_only)
    return out


#: Largest --certificate file [bytes] (a proof of the 0.1 box is a few MB of cell tree)
PROOF_MAX_BYTES = 256 << 20


def _read_proof(path: Path) -> tuple[dict | None, str | None]:
    """The JSON proof of --certificate, or an error line naming the file."""
    import json

    try:
        if path.stat().st_size > PROOF_MAX_BYTES:
            return None, f"{path}: --certificate: larger than {PROOF_MAX_BYTES} bytes, not a proof file."
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        return None, f"{path}: --certificate: cannot read ({exc.__class__.__name__}: {exc.strerror or exc})."
    except (UnicodeDecodeError, ValueError) as exc:
        return None, f"{path}: --certificate: not a JSON proof ({' '.join(str(exc).split())[:200]})."
    if not isinstance(doc, dict) or "proof" not in doc or "gains_sha256" not in doc:
        return None, f"{path}: --certificate: expected an object with keys gains_sha256 and proof (--certificate-out)."
    return doc, None


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._") or "report"


def report_folders(reports) -> list[str]:
    """The ``--report DIR/<folder>`` of each report with several inputs: the slug of its name,
    made unique in input order (``<name>``, ``<name>-2``, ...; :func:`.verify.output.unique_names`).

    Parameters
    ----------
    reports : sequence of VerifyReport
        The reports, in input order.

    Returns
    -------
    list of str
        One folder name per report.
    """
    from .verify.output import unique_names

    return unique_names(_slug(r.name) for r in reports)


def _internal(output, path: str, exc: BaseException, during: str = ""):
    """Report an unexpected exception: one line (the traceback too with SLUNG_DEBUG=1); exit 3."""
    where = f"{during} {path}" if during else path
    msg = " ".join(f"internal error: {where}: {exc.__class__.__name__}: {exc}".split())
    if _debug():
        traceback.print_exception(exc)
    _err(msg)
    return output.InputError(source=path, message=msg, exit_code=3)


def main(argv: list[str] | None = None) -> int:
    """Run ``slung-verify``; returns the exit code (0 pass, 1 fail, 2 bad input, 3 inconclusive).

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default ``sys.argv[1:]``); ``synth ...`` runs :func:`slung_ctrl.synth.cli.main`.

    Returns
    -------
    int
        The exit code (130 on an interrupt).
    """
    args_list = sys.argv[1:] if argv is None else list(argv)
    if args_list[:1] == ["synth"]:  # `slung-verify synth GAINS.yaml -o TUNED.yaml`; a file named synth: ./synth
        from .synth.cli import main as synth_main

        return synth_main(args_list[1:])
    parser = build_parser()
    try:
        args = parser.parse_args(args_list)
    except SystemExit as exc:           # --help, --version, usage errors
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    return _run(args)


def _run(args: argparse.Namespace) -> int:
    """Verify every input of the parsed command line; returns the exit code."""
    from .verify import output

    # Usage problems are found before minutes of verification, and leave no files behind.
    for opt, path, folder in (("--json", args.json, False), ("--junit", args.junit, False),
                              ("--report", args.report, True)):
        msg = _check_output(opt, path, folder=folder)
        if msg:
            _err(msg)
            return 2
    if args.json is not None and args.junit is not None and args.json.resolve() == args.junit.resolve():
        _err(f"{args.json}: --json and --junit must name different files.")
        return 2
    if args.report is not None and importlib.util.find_spec("slung_ctrl.report") is None:
        _err(f"{args.report}: --report: HTML/PDF reports are not available yet in this version "
             "(use --json or --junit).")
        return 2

    targets = expand_inputs(args.inputs)
    multi = len(args.inputs) > 1 or any(Path(p).is_dir() for p in args.inputs)
    msg = _proof_options(args, multi)
    if msg:
        _err(msg)
        return 2
    show_progress = output.progress_wanted(sys.stderr, disabled=args.no_progress)
    scheduler, msg = _engine(args)
    if msg:
        _err(msg)
        return 2
    if scheduler is not None:
        return _run_distributed(args, targets, multi, scheduler, show_progress)
    outcomes: list = []
    configs: dict = {}                  # id(report) -> the VerifyConfig it verified (for --report)
    bar = None
    t_start = time.perf_counter()
    try:
        if show_progress:
            bar = output.ProgressBar(sys.stderr, label="", files=len(targets) if multi else 1)
        for index, (path, error) in enumerate(targets):
            config, failed = _load_target(path, error, args.max_bytes, output)
            if failed is not None:
                outcomes.append(failed)
                if bar:
                    bar.finish_file(index)
                continue
            if bar:
                bar.start_file(index, Path(path).name if multi else "")
            t0 = time.perf_counter()
            try:
                with warnings.catch_warnings():
                    if not _debug():    # solver chatter; every certificate is re-checked anyway
                        warnings.simplefilter("ignore")
                    report = _verify(config, quick=args.quick, seed=args.seed, progress=bar, **_run_options(args))
            except Exception as exc:  # noqa: BLE001 - the contract: one line, exit 3
                if bar:
                    bar.close()
                    bar.finish_file(index)
                outcomes.append(_internal(output, path, exc))
                continue
            if bar:
                bar.close()
            wall = time.perf_counter() - t0
            if outcomes:
                print()
            print(output.format_report(report))
            if args.timings:
                print(output.format_timings(report, extra={"total (wall)": wall}))
            sys.stdout.flush()
            outcomes.append(report)
            configs[id(report)] = config
            if bar:
                bar.finish_file(index)
        if bar:
            bar.close()
    except KeyboardInterrupt:
        if bar:
            bar.close()
        _err("interrupted: no output files were written.")
        return EXIT_INTERRUPTED
    return _finish(args, outcomes, configs, multi, t_start, output)


def _load_target(path: str, error: str | None, max_bytes: int | None, output):
    """``(config, None)`` of a loadable input, else ``(None, InputError)`` (its line is on stderr)."""
    from .config import load
    from .errors import ConfigError

    if error is not None:
        _err(error)
        return None, output.InputError(source=path, message=error, exit_code=2)
    try:
        with warnings.catch_warnings():
            if not _debug():    # numpy chatter on absurd numbers: the message says what is wrong
                warnings.simplefilter("ignore")
            return load(path, max_bytes=max_bytes), None
    except ConfigError as exc:
        _err(str(exc))
        return None, output.InputError(source=path, message=" ".join(str(exc).split()), exit_code=2)
    except Exception as exc:  # noqa: BLE001 - a loader bug, not the user's input
        return None, _internal(output, path, exc, "loading")


def _engine(args) -> tuple[str | None, str | None]:
    """Where the run goes (:func:`slung_ctrl.parallel.engine` of --workers and --scheduler)."""
    from . import parallel

    return parallel.engine(args.workers, args.scheduler)


def _verify_on_worker(config, quick: bool, seed: int | None, options: dict, index: int, workers: int, debug: bool,
                      shard: bool = True):
    """The task of one gain file on a cluster worker: :func:`_verify`, progress sent to the
    client; ``(report, wall)``. With ``shard`` the Monte-Carlo sample blocks are sub-tasks of the
    same cluster (the task secedes while they run), else they run here, block by block (the same
    blocks and numbers: :mod:`slung_ctrl.parallel`)."""
    from . import parallel

    def progress(stage, fraction, *, runs=None):
        parallel.emit({"file": index, "stage": stage, "fraction": float(fraction),
                       "runs": None if runs is None else [int(runs[0]), int(runs[1])]})

    t0 = time.perf_counter()
    with warnings.catch_warnings():
        if not debug:           # solver chatter; every certificate is re-checked anyway
            warnings.simplefilter("ignore")
        report = _verify(config, quick=quick, seed=seed, progress=progress,
                         executor=parallel.worker_executor(workers) if shard else None, **options)
    return report, time.perf_counter() - t0


def _file_work(config, quick: bool) -> float:
    """A file's relative cost on a cluster, to run the longest first: its Monte-Carlo runs times
    their steps (most of a run; the box of plants doubles the runs), as :mod:`.verify.checks` sets them."""
    from .verify.checks import MC_DT, QUICK

    sim = config.simulation
    n = QUICK["mc_samples"] if quick else sim.samples
    horizon = min(sim.horizon, QUICK["mc_horizon"]) if quick else sim.horizon
    return float(n) * (1.0 if getattr(config, "plant", None) is None else 2.0) * horizon / MC_DT


def _run_distributed(args, targets, multi: bool, scheduler: str, show_progress: bool) -> int:
    """:func:`_run` on a Dask cluster: every file loaded here, verified as a task (retried on a
    lost worker), printed in input order as it completes; then the same outputs as serially."""
    import contextlib

    from . import parallel
    from .verify import output

    t_start = time.perf_counter()
    outcomes: list = []
    configs: dict = {}
    loaded = [_load_target(path, error, args.max_bytes, output) for path, error in targets]
    if not any(c is not None for c, _ in loaded):
        return _finish(args, [o for _, o in loaded], configs, multi, t_start, output)
    bar = output.ProgressBar(sys.stderr, files=len(targets) if multi else 1) if show_progress else None
    futures: list = []
    client = None
    try:
        with contextlib.ExitStack() as stack:
            try:
                client = stack.enter_context(parallel.local_cluster(args.workers) if scheduler == "local"
                                             else parallel.connect(scheduler))
            except Exception as exc:  # noqa: BLE001 - cannot start or reach the cluster: nothing was verified
                where = f"a local cluster of {args.workers} workers" if scheduler == "local" else scheduler
                _err(f"cannot start or reach the Dask cluster ({where}): {exc.__class__.__name__}: {exc}")
                return 3
            workers = args.workers if scheduler == "local" else max(1, len(client.scheduler_info()["workers"]))
            if bar:
                def on_event(event):
                    msg = event[1] if isinstance(event, tuple) else event
                    i = int(msg["file"])
                    bar.update(i, msg["stage"], msg["fraction"], runs=None if msg["runs"] is None else tuple(msg["runs"]),
                               label=Path(targets[i][0]).name if multi else "")
                client.subscribe_topic(parallel.PROGRESS_TOPIC, on_event)
            try:
                opts = _run_options(args)
                rank, shard = parallel.file_plan([None if c is None else _file_work(c, args.quick)
                                                  for c, _ in loaded], workers)
                futures = [None] * len(loaded)
                for index in sorted(rank, key=rank.get):    # submitted (and run) longest first
                    futures[index] = client.submit(
                        _verify_on_worker, loaded[index][0], args.quick, args.seed, opts, index, workers, _debug(),
                        index in shard, key=f"slung-verify-{index}-{os.getpid()}-{time.time_ns()}", pure=False,
                        retries=parallel.TASK_RETRIES, priority=-rank[index])
                    if bar:                                 # files count as they finish, in any order
                        futures[index].add_done_callback(lambda _f, i=index: bar.finish_file(i))
                for index, ((config, failed), fut) in enumerate(zip(loaded, futures)):
                    path = targets[index][0]
                    if failed is not None:
                        outcomes.append(failed)
                        if bar:
                            bar.finish_file(index)
                        continue
                    try:
                        report, wall = fut.result()
                    except Exception as exc:  # noqa: BLE001 - after its retries: one line, exit 3
                        with bar.paused() if bar else contextlib.nullcontext():
                            outcomes.append(_internal(output, path, exc, "on the cluster (after "
                                                      f"{parallel.TASK_RETRIES} retries) verifying"))
                        continue
                    with bar.paused() if bar else contextlib.nullcontext():   # no redraw amid the table
                        if outcomes:
                            print()
                        print(output.format_report(report))
                        if args.timings:
                            print(output.format_timings(report, extra={"total (wall)": wall}))
                        sys.stdout.flush()
                    outcomes.append(report)
                    configs[id(report)] = config
            except KeyboardInterrupt:    # cancel the cluster's tasks before the cluster closes
                with contextlib.suppress(Exception):
                    client.cancel([f for f in futures if f is not None], force=True)
                raise
            if bar:
                client.unsubscribe_topic(parallel.PROGRESS_TOPIC)
                bar.close()
    except KeyboardInterrupt:
        if bar:
            bar.close()
        _err("interrupted: the cluster's tasks were cancelled; no output files were written.")
        return EXIT_INTERRUPTED
    return _finish(args, outcomes, configs, multi, t_start, output)


def _finish(args, outcomes: list, configs: dict, multi: bool, t_start: float, output) -> int:
    """The overall line (several inputs), the output files and the exit code of a run."""
    if multi:
        print()
        print(output.format_overall(outcomes))
        if args.timings:
            print(f"total wall time: {output.fmt_num(time.perf_counter() - t_start)} s")
    code = output.worst_exit(o.exit_code for o in outcomes)
    reports = [o for o in outcomes if not isinstance(o, output.InputError)]
    if not multi and not reports:
        return code                     # nothing verified: no output files
    return output.worst_exit([code, _write_outputs(args, outcomes, reports, multi, output, configs)])


def _proof_options(args, multi: bool) -> str | None:
    """Usage problems of --certificate, --certificate-only and --certificate-out; reads the proof."""
    args.given_proof = None
    if args.certificate_only and args.certificate is None:
        return "--certificate-only needs --certificate FILE."
    if (args.certificate is not None or args.certificate_out is not None) and multi:
        return "--certificate and --certificate-out take one gains file (a proof belongs to one file)."
    msg = _check_output("--certificate-out", args.certificate_out)
    if msg:
        return msg
    if args.certificate is not None:
        args.given_proof, msg = _read_proof(args.certificate)
        return msg
    return None


def _write_proof(path: Path, report) -> None:
    """--certificate-out: the report's region proof, or a stderr line saying there is none."""
    import json

    proof = dict(dict(report.certificates).get("roa") or {}).get("proof")
    if proof is None:
        _err(f"{path}: --certificate-out: not written: the region evidence is the LDI certificate "
             "(no shell proof was needed or counted).")
        return
    from .io import atomic_write

    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda f: f.write(json.dumps(proof)))


def _write_outputs(args, outcomes, reports, multi: bool, output, configs: dict) -> int:
    """Write --json, --junit and --report; returns 0, 2 (cannot write) or 3 (internal error)."""
    def json_job():
        args.json.parent.mkdir(parents=True, exist_ok=True)
        output.write_json(args.json, output.json_document(outcomes, multi=multi, timings=args.timings))

    def junit_job():
        args.junit.parent.mkdir(parents=True, exist_ok=True)
        output.write_junit(args.junit, outcomes, timings=args.timings)

    def reports_job():
        from .report import write_report

        # inputs that share a name get distinct folders: <name>, <name>-2, ... in input order
        for r, folder in zip(reports, report_folders(reports)):
            write_report(r, args.report if not multi else args.report / folder, config=configs[id(r)])

    jobs = []
    if args.json is not None:
        jobs.append((args.json, json_job))
    if args.junit is not None:
        jobs.append((args.junit, junit_job))
    if args.report is not None:
        jobs.append((args.report, reports_job))
    if args.certificate_out is not None and reports:
        jobs.append((args.certificate_out, lambda: _write_proof(args.certificate_out, reports[0])))
    code = 0
    for path, job in jobs:
        try:
            job()
        except OSError as exc:
            _err(f"{path}: cannot write ({exc.__class__.__name__}: {exc.strerror or exc}).")
            code = output.worst_exit([code, 2])
        except Exception as exc:  # noqa: BLE001
            if _debug():
                traceback.print_exc()
            _err(f"internal error: writing {path}: {exc.__class__.__name__}: {exc}")
            code = output.worst_exit([code, 3])
    return code


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
