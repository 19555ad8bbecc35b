"""The tuned gains file: the input document with new gains and a header that says what was done.

The input text is edited in place rather than re-dumped, so every comment and key order of the
user's file survives: the six gain scalars are replaced (by their YAML node spans), ``name``
gets a ``-synth`` suffix, the ``synthesis:`` section is commented out (``slung-verify`` does not
read it), and the leading comment block is replaced by a header recording the objective, the
method, the bounds, the gains and the margins before and after. The result is parsed back with
:func:`slung_ctrl.config.loads` and must give exactly the synthesised gains before it is
written, atomically (:func:`slung_ctrl.io.atomic_write`).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import yaml

from .. import __version__
from ..io import atomic_write
from ..errors import ConfigError
from .core import SynthesisResult, report_margins, smallest_margin
from .settings import strip_section
from .vector import GAIN_NAMES, SIG_DIGITS, gains_to_vector

__all__ = ["render_tuned", "write_tuned", "check_output_path", "format_gain"]


def format_gain(v: float) -> str:
    """A gain as YAML text that PyYAML reads back as exactly the same float.

    The shortest of 4..17 significant digits that round-trips (searched gains have 4); a
    mantissa without a dot gets ``.0``, because PyYAML reads ``1e-05`` as a string.

    Parameters
    ----------
    v : float
        The gain.

    Returns
    -------
    str
        Its YAML text.
    """
    v = float(v)
    for digits in range(SIG_DIGITS, 18):
        s = f"{v:.{digits}g}"
        mant, _, exp = s.partition("e")
        if "." not in mant and "inf" not in mant and "nan" not in mant:
            mant += ".0"
        s = mant + (f"e{exp}" if exp else "")
        if yaml.safe_load(s) == v:
            return s
    raise ValueError(f"cannot write {v!r} as a YAML float")  # pragma: no cover


def check_output_path(path: str | os.PathLike, *, source: str | None = None) -> Path:
    """The output path, or ConfigError (one sentence) if it cannot be written; checked before any work.

    Parameters
    ----------
    path : str or PathLike
        The output file.
    source : str, optional
        The input file, which the output must differ from.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ConfigError
        A folder, a missing or unwritable folder, an unwritable file, or the input itself.
    """
    p = Path(path)
    if p.is_dir():
        raise ConfigError(f"{p}: the output must name a file, got a folder.")
    parent = p.parent
    if not parent.is_dir():
        raise ConfigError(f"{p}: cannot write the output: the folder '{parent}' does not exist.")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(f"{p}: cannot write the output: the folder '{parent}' is not writable.")
    if p.exists() and not os.access(p, os.W_OK):
        raise ConfigError(f"{p}: cannot write the output: the file is not writable.")
    if source is not None and p.exists() and Path(source).exists() and os.path.samefile(p, source):
        raise ConfigError(f"{p}: the output must differ from the input gains file.")
    return p


def _spans(text: str) -> dict:
    """Character spans of the gain scalars and of the name value: key -> (start, end)."""
    node = yaml.compose(text, Loader=yaml.SafeLoader)
    out = {}
    if not isinstance(node, yaml.MappingNode):
        return out
    top = {k.value: v for k, v in node.value if isinstance(k, yaml.ScalarNode)}
    if "name" in top and isinstance(top["name"], yaml.ScalarNode):
        out["name"] = (top["name"].start_mark.index, top["name"].end_mark.index)
    g = top.get("gains")
    if isinstance(g, yaml.MappingNode):
        for tk, tv in g.value:
            if isinstance(tv, yaml.MappingNode):
                for kk, kv in tv.value:
                    if isinstance(kv, yaml.ScalarNode):
                        out[f"{tk.value}.{kk.value}"] = (kv.start_mark.index, kv.end_mark.index)
    return out


def _fmt(x: float) -> str:
    if not np.isfinite(x):
        return "inf" if x > 0 else ("-inf" if x < 0 else "nan")
    return f"{x:.4g}"


def header(result: SynthesisResult) -> list[str]:
    """The comment lines that open the tuned file.

    Parameters
    ----------
    result : SynthesisResult
        The synthesis.

    Returns
    -------
    list of str
        ``#`` comment lines.
    """
    cfg, st, sr = result.config, result.settings, result.search
    b0, b1 = gains_to_vector(cfg.gains, log=False), gains_to_vector(result.gains, log=False)
    lines = [
        "# expect: pass",
        f"# Synthesised by `slung-verify synth` (slung-ctrl {__version__}) from {cfg.source}",
        f"# (sha256 {cfg.sha256[:16]}), seed {st.seed}, {'quick' if result.quick else 'full'} verification.",
        "# Optimised: the six cascade gains (log-gains within the bounds below) to maximise the smallest",
        "# normalised margin (> 0 passes) over the required checks: phase and gain margins of each tier,",
        "# tier separation, closed-loop eigenvalues, certified decay rate and certified region relative",
        *(["# to requirements.region, the steady offset under requirements.mass_error;"]
          if cfg.requirements.mass_error is not None else []),
        f"# {'' if cfg.requirements.mass_error is not None else 'to requirements.region; '}subject to a tier-1 bandwidth <= {_fmt(st.inner_bandwidth_max)} rad/s and the "
        "vehicle's",
        "# thrust and moment limits. Method: slung_ctrl.synth.search (Nelder-Mead on the linear margins,",
        f"# then a compass search with the region certificate): {sr.n_linear} linear evaluations, {sr.n_roa} "
        "certificates.",
    ]
    if result.kept_start:
        lines.append("# No candidate verified better than the starting gains: they are kept unchanged.")
    c = result.constants
    if c:
        lines.append("# Proof constants for these gains (slung_ctrl.verify.conditions.derive_constants): "
                     + ", ".join(f"{k} {_fmt(float(c[k]))}" for k in ("c_Q", "c1", "c2") if k in c
                                 and isinstance(c[k], (int, float))) + ".")
    lines += ["#", f"# {'gain':24s}{'before':>12s}{'after':>12s}   bounds"]
    for name, v0, v1, (lo, hi) in zip(GAIN_NAMES, b0, b1, st.bounds):
        bound = _fmt(lo) if lo == hi else f"[{_fmt(lo)}, {_fmt(hi)}]"
        lines.append(f"#   {name:22s}{_fmt(v0):>12s}{_fmt(v1):>12s}   {bound}")
    if result.before is not None and result.after is not None:
        m0, m1 = report_margins(result.before), report_margins(result.after)
        ids = [i for i in dict.fromkeys(list(m0) + list(m1))]
        lines.append(f"# {'required check (normalised margin)':58s}{'before':>10s}{'after':>10s}")
        for i in ids:
            lines.append(f"#   {i:56s}{_fmt(m0.get(i, np.inf)):>10s}{_fmt(m1.get(i, np.inf)):>10s}")
        s0, s1 = smallest_margin(result.before), smallest_margin(result.after)
        lines.append(f"#   {'smallest':56s}{_fmt(s0[0]):>10s}{_fmt(s1[0]):>10s}")
        lines.append(f"# verdict before: {result.before.verdict}, after: {result.after.verdict} "
                     f"(slung-verify{' --quick' if result.quick else ''}).")
    return lines


def render_tuned(text: str, result: SynthesisResult) -> str:
    """The tuned document: ``text`` (the input) with the result's gains and a header.

    Parameters
    ----------
    text : str
        The input gains document.
    result : SynthesisResult
        The synthesis.

    Returns
    -------
    str
        The tuned document.

    Raises
    ------
    ConfigError
        If the input's gains are not plain scalars that can be replaced in place.
    """
    from ..config import loads

    spans = _spans(text)
    new = dict(zip(GAIN_NAMES, gains_to_vector(result.gains, log=False)))
    missing = [n for n in GAIN_NAMES if n not in spans]
    if missing:
        raise ConfigError(f"{result.config.source}: gains.{missing[0]} must be a plain number to be rewritten.")
    edits = [(spans[n], format_gain(new[n])) for n in GAIN_NAMES]
    if "name" in spans:
        edits.append((spans["name"], yaml.safe_dump(f"{result.config.name}-synth", default_style=None).splitlines()[0]))
    out = text
    for (a, b), rep in sorted(edits, key=lambda e: -e[0][0]):
        out = out[:a] + rep + out[b:]
    _, rng = strip_section(out)
    lines = out.splitlines()
    if rng is not None:
        first, last = rng
        lines[first:last + 1] = (["# synthesis settings of this run (commented out: slung-verify does not read them):"]
                                 + ["# " + ln if ln.strip() else "#" for ln in lines[first:last + 1]])
    k = 0
    while k < len(lines) and (not lines[k].strip() or lines[k].lstrip().startswith("#")):
        k += 1
    body = lines[k:]
    doc = "\n".join(header(result) + body) + "\n"
    check = loads(doc, source=str(result.config.source))
    got = gains_to_vector(check.gains, log=False)
    if not np.array_equal(got, gains_to_vector(result.gains, log=False)):  # pragma: no cover - a rendering bug
        raise RuntimeError(f"the tuned document does not hold the synthesised gains: {got} != "
                           f"{gains_to_vector(result.gains, log=False)}")
    return doc


def write_tuned(path: str | os.PathLike, text: str, result: SynthesisResult) -> Path:
    """Render and write the tuned file atomically; ConfigError if it cannot be written (nothing is left).

    Parameters
    ----------
    path : str or PathLike
        The output file.
    text : str
        The input gains document.
    result : SynthesisResult
        The synthesis.

    Returns
    -------
    Path
        The written file.

    Raises
    ------
    ConfigError
        The file cannot be written (named in the message); no partial file is left.
    """
    p = check_output_path(path, source=result.config.source)
    doc = render_tuned(text, result)
    try:
        atomic_write(p, lambda f: f.write(doc))
    except OSError as exc:
        raise ConfigError(f"{p}: cannot write the output ({exc.__class__.__name__}: {exc.strerror or exc}).") from None
    return p
