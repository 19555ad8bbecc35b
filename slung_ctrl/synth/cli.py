"""``slung-verify synth GAINS.yaml -o TUNED.yaml``: synthesise gains that pass the gate.

::

    slung-verify synth GAINS.yaml -o TUNED.yaml [--quick] [--seed N] [--budget-linear N]
                       [--budget-roa N] [--budget-shell N] [--no-progress] [--workers N | --scheduler ADDRESS]

With ``--workers N`` or ``--scheduler ADDRESS`` the certificates the search may ask for next are
computed ahead in parallel on a Dask cluster (:meth:`.search.Problem.prefetch`), and the gate's
Monte Carlo runs there: the same gains are written as by the serial run.

Exit codes: 0 the tuned file was written and passes ``slung-verify`` (``--quick``: its quick
mode); 2 bad input or usage (malformed gains file or ``synthesis:`` section, empty or inverted
bounds, an output path that cannot be written, or an **unreachable target**: no gain set within
the bounds and budget passes); 3 internal error; 130 interrupted. Errors are one line on stderr
and leave no file behind.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import traceback
from pathlib import Path

__all__ = ["main", "build_parser", "synth_file", "unreachable_message"]

PROG = "slung-verify synth"
EXIT_INTERRUPTED = 130


def _count(s: str, minimum: int) -> int:
    try:
        v = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {s!r}") from None
    if v < minimum:
        raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {s!r}")
    return v


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``slung-verify synth``.

    Returns
    -------
    argparse.ArgumentParser
        The parser.
    """
    p = argparse.ArgumentParser(
        prog=PROG,
        description="Search the six cascade gains (log-gains within synthesis.bounds) for the largest smallest "
                    "normalised margin of the verification gate, and write a gains file that passes it.",
        epilog="exit codes: 0 written and passing, 2 bad input, unwritable output or unreachable target, "
               "3 internal error. The synthesis: section of GAINS.yaml sets bounds, weights, the inner-loop "
               "bandwidth cap and budgets (see slung_ctrl.synth.settings).")
    p.add_argument("input", metavar="GAINS.yaml", help="starting gains (and an optional synthesis: section)")
    p.add_argument("-o", "--output", required=True, type=Path, metavar="TUNED.yaml", help="where to write the result")
    p.add_argument("--quick", action="store_true", help="certificates and final verification as slung-verify --quick")
    p.add_argument("--seed", type=lambda s: _count(s, 0), metavar="N", help="search seed (default: synthesis.seed)")
    p.add_argument("--budget-linear", type=lambda s: _count(s, 1), metavar="N", help="linear evaluations")
    p.add_argument("--budget-roa", type=lambda s: _count(s, 0), metavar="N", help="region certificates")
    p.add_argument("--budget-shell", type=lambda s: _count(s, 0), metavar="N",
                   help="finalists scored with the gate's shell certificate (full mode; up to 180 s each)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (there is none unless stderr is a TTY)")
    p.add_argument("--workers", type=lambda s: _count(s, 1), metavar="N", default=1,
                   help="compute candidates' certificates ahead and the gate's Monte Carlo on a local Dask cluster of "
                        "N processes (the `cluster` extra); the result does not depend on N")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="use the existing Dask scheduler at ADDRESS instead (default $DASK_SCHEDULER_ADDRESS)")
    return p


def unreachable_message(result) -> str:
    """One sentence for a result that does not pass the gate.

    Parameters
    ----------
    result : SynthesisResult
        The synthesis.

    Returns
    -------
    str
        The message, starting with the input's path.
    """
    m, which = result.margin_after
    if result.after is not None:
        failing = [c.id for c in result.after.checks if c.required and c.status != "pass"]
        what = f"{result.after.verdict}: {', '.join(failing[:3])}{' ...' if len(failing) > 3 else ''}; "
    else:
        what = ""
    # the region margin is t - 1: say how much of the required region the best certificate covers
    reach = f", the certified set covers {1.0 + m:.3g} x requirements.region" if which == "roa.contains_region" else ""
    return (f"{result.config.source}: unreachable target: the best gains found within synthesis.bounds "
            f"({result.search.n_linear} linear evaluations, {result.search.n_roa} certificates) do not pass "
            f"({what}smallest normalised margin {m:.4g} at {which}{reach}); widen the bounds, raise the budget or "
            "relax the requirements.")


def synth_file(input_path: str | Path, output_path: str | Path, *, quick: bool = False, seed: int | None = None,
               budget_linear: int | None = None, budget_roa: int | None = None, budget_shell: int | None = None,
               progress=None, executor=None):
    """Synthesise from a gains file and write the tuned file; returns the :class:`SynthesisResult`.

    Parameters
    ----------
    input_path : str or Path
        The gains file (with an optional ``synthesis:`` section).
    output_path : str or Path
        Where to write the tuned file.
    quick : bool
        Certificates and final verification as ``slung-verify --quick`` (default False).
    seed : int, optional
        Overrides ``synthesis.seed``.
    budget_linear, budget_roa, budget_shell : int, optional
        Override ``synthesis.budget``.
    progress : callable, optional
        ``progress(stage, fraction)``.
    executor : slung_ctrl.parallel executor, optional
        Where region certificates are computed ahead (:class:`.search.Problem`; a Dask cluster's
        workers); None: all in this process. The result does not depend on it.

    Returns
    -------
    SynthesisResult
        The result (written).

    Raises
    ------
    ConfigError
        Bad input, an output path that cannot be written (checked before any work), or an
        unreachable target (the result does not pass): nothing is written in either case.
    """
    from ..errors import ConfigError
    from . import settings as _settings
    from .core import synthesise
    from .tuned import check_output_path, write_tuned

    from ..config import read_text

    src = Path(input_path)
    check_output_path(output_path, source=str(src))
    text = read_text(input_path)        # size-checked before reading, UTF-8 (slung_ctrl.config)
    cfg, st = _settings.loads(text, source=str(input_path))
    over = {k: v for k, v in (("seed", seed), ("budget_linear", budget_linear), ("budget_roa", budget_roa),
                              ("budget_shell", budget_shell)) if v is not None}
    if over:
        st = dataclasses.replace(st, **over)
    if st.objective != "margins":
        raise ConfigError(f"{src}: synthesis.objective {st.objective!r} is for analysis (slung_ctrl.synth.tracking): "
                          "`slung-verify synth` writes only gains that pass the gate (objective: margins).")
    result = synthesise(cfg, st, quick=quick, progress=progress, executor=executor)
    if result.unreachable or not result.passed:
        raise ConfigError(unreachable_message(result))
    write_tuned(output_path, text, result)
    return result


def _err(line: str) -> None:
    print(" ".join(str(line).split()), file=sys.stderr, flush=True)


def format_result(result) -> str:
    """A short stdout summary: gains and smallest margins before and after.

    Parameters
    ----------
    result : SynthesisResult
        A verified synthesis (``before`` and ``after`` set).

    Returns
    -------
    str
        The summary lines.
    """
    from .vector import GAIN_NAMES, gains_to_vector

    b0, b1 = gains_to_vector(result.config.gains, log=False), gains_to_vector(result.gains, log=False)
    out = [f"synthesised {result.config.name}: verdict {result.before.verdict} -> {result.after.verdict}"]
    for n, a, b in zip(GAIN_NAMES, b0, b1):
        out.append(f"  {n:18s} {a:>10.4g} -> {b:<10.4g}")
    (m0, w0), (m1, w1) = result.margin_before, result.margin_after
    out.append(f"  smallest normalised margin {m0:.4g} ({w0}) -> {m1:.4g} ({w1})")
    out.append(f"  {result.search.n_linear} linear evaluations, {result.search.n_roa} certificates"
               + ("; the starting gains were kept" if result.kept_start else ""))
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    """Run ``slung-verify synth``; returns the exit code (0, 2, 3 or 130).

    Parameters
    ----------
    argv : list of str, optional
        The arguments after ``synth`` (None: argparse reads ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code.
    """
    import os
    import warnings

    from ..errors import ConfigError
    from ..verify import output

    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    import contextlib

    from .. import parallel

    scheduler, msg = parallel.engine(args.workers, args.scheduler)
    if msg:
        _err(msg)
        return 2
    bar = output.ProgressBar(sys.stderr) if output.progress_wanted(sys.stderr, disabled=args.no_progress) else None
    debug = os.environ.get("SLUNG_DEBUG", "").strip().lower() not in ("", "0", "false", "no")
    try:
        with contextlib.ExitStack() as stack, warnings.catch_warnings():
            if not debug:
                warnings.simplefilter("ignore")
            executor = None
            if scheduler is not None:
                client = stack.enter_context(parallel.local_cluster(args.workers) if scheduler == "local"
                                             else parallel.connect(scheduler))
                n = args.workers if scheduler == "local" else max(1, len(client.scheduler_info()["workers"]))
                executor = parallel.DaskExecutor(client, workers=n)
            result = synth_file(args.input, args.output, quick=args.quick, seed=args.seed,
                                budget_linear=args.budget_linear, budget_roa=args.budget_roa,
                                budget_shell=args.budget_shell, progress=bar, executor=executor)
    except ConfigError as exc:
        if bar:
            bar.close()
        _err(str(exc))
        return 2
    except KeyboardInterrupt:
        if bar:
            bar.close()
        _err("interrupted: no output file was written.")
        return EXIT_INTERRUPTED
    except Exception as exc:  # noqa: BLE001 - the contract: one line, exit 3
        if bar:
            bar.close()
        if debug:
            traceback.print_exception(exc)
        _err(f"internal error: {args.input}: {exc.__class__.__name__}: {exc}")
        return 3
    if bar:
        bar.close()
    print(format_result(result))
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
