"""A parametrised cvxpy problem solved by Clarabel without importing cvxpy: the same data, the same solves.

cvxpy compiles a DPP problem (one whose data are affine in its parameters) once into a map
from the parameter vector to the conic program's data (``A``, ``b``, ``c``, the cones); each
later solve applies that map and hands the data to Clarabel. Importing cvxpy takes ~0.5 s and
every solve ~10 ms of cvxpy's Python around Clarabel's own work. :class:`Replay` keeps that
compiled map (cvxpy's own arrays) and does with it what cvxpy 1.9 does, operation for operation
(the same scipy calls on the same arrays: ``reduced_mat @ param_vec``, the CSC matrix of the
result, its last column as ``b``, ``A = -M[:, :-1]``; an empty quadratic term; the cones in
cvxpy's order; a fresh ``clarabel.DefaultSolver`` with cvxpy's settings), so Clarabel receives
the same bytes and returns the same iterates, and the variables are read from its ``x`` at the
places cvxpy reads them.

Nothing relies on this being right: it is checked when a replay is captured (:meth:`Replay.capture`
compares the replayed data with cvxpy's, bit for bit, and the replayed solve's variables with
cvxpy's for the same parameters, and refuses on any difference), and whatever a solve returns
is an SDP solver's proposal, which the certificates re-check a posteriori with numpy (the
re-check decides, never the solver). A replay is kept on disk (:func:`load`, :func:`save`;
``__pycache__`` beside this module, pickled, as numba's cache) under a key of the versions of
cvxpy, Clarabel, scipy, numpy and Python and of the source files that build the problem, so
that any change there captures it again. ``SLUNG_CTRL_SDP_CACHE=0`` disables it (cvxpy solves
everything, as without this module).
"""

from __future__ import annotations

import hashlib
import os
import pickle
import sys
import tempfile
from pathlib import Path

import numpy as np

from ..io import umask_mode

__all__ = ["Replay", "load", "save", "cache_key", "CACHE_ENV", "CVXPY_STATUS"]

#: Environment variable: ``0`` (or ``false``, ``no``) never uses (nor writes) a stored replay.
CACHE_ENV = "SLUNG_CTRL_SDP_CACHE"
#: Clarabel's status -> cvxpy's (``cvxpy.reductions.solvers.conic_solvers.clarabel_conif.CLARABEL.STATUS_MAP``);
#: any other status is cvxpy's "solver_error", for which cvxpy raises: :meth:`Replay.solve`
#: then returns None and the caller asks cvxpy.
CVXPY_STATUS = {"Solved": "optimal", "PrimalInfeasible": "infeasible", "DualInfeasible": "unbounded",
                "AlmostSolved": "optimal_inaccurate", "AlmostPrimalInfeasible": "infeasible_inaccurate",
                "AlmostDualInfeasible": "unbounded_inaccurate", "MaxIterations": "user_limit",
                "MaxTime": "user_limit"}
_SOLUTION_PRESENT = ("optimal", "optimal_inaccurate", "user_limit")   # cvxpy.settings.SOLUTION_PRESENT
_FORMAT = 1
_DIR = Path(__file__).resolve().parent / "__pycache__"


def _disabled() -> bool:
    return os.environ.get(CACHE_ENV, "").strip().lower() in ("0", "false", "no")


def cache_key(name: str, sources: tuple[Path, ...], extra: tuple = ()) -> str:
    """The key of a stored replay: the problem's name, the versions of the packages whose code
    makes or solves the data, the bytes of ``sources`` (the modules that build the problem) and
    ``extra`` (its sizes).

    Parameters
    ----------
    name : str
        The problem's name.
    sources : tuple of Path
        Files whose content defines the problem.
    extra : tuple
        Anything else it depends on (reprs are hashed).

    Returns
    -------
    str
        ``"<name>-<sha256 prefix>"``.
    """
    from importlib import metadata

    h = hashlib.sha256(f"{_FORMAT}|{sys.version}|{extra!r}".encode())
    for pkg in ("cvxpy", "clarabel", "scipy", "numpy"):
        try:
            h.update(f"|{pkg}={metadata.version(pkg)}".encode())
        except metadata.PackageNotFoundError:
            h.update(f"|{pkg}=-".encode())
    for path in sources + (Path(__file__),):
        h.update(Path(path).read_bytes())
    return f"{name}-{h.hexdigest()[:24]}"


def load(key: str) -> Replay | None:
    """The stored replay of ``key``, or None (none stored, unreadable, or disabled by
    :data:`CACHE_ENV`).

    Parameters
    ----------
    key : str
        From :func:`cache_key`.

    Returns
    -------
    Replay or None
    """
    if _disabled():
        return None
    try:
        with open(_DIR / f"{key}.pkl", "rb") as f:
            got = pickle.load(f)
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError, ValueError, TypeError):
        return None
    return got if isinstance(got, Replay) and got.key == key else None


def save(replay: Replay) -> None:
    """Store ``replay`` under its key (atomically; nothing when the folder is not writable or
    :data:`CACHE_ENV` disables it).

    Parameters
    ----------
    replay : Replay
        A captured replay.
    """
    if _disabled():
        return
    tmp = None
    try:
        _DIR.mkdir(exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=_DIR, prefix=f".{replay.key}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            pickle.dump(replay, f, pickle.HIGHEST_PROTOCOL)
        os.chmod(tmp, umask_mode(0o666))   # as an ordinary file (mkstemp makes it 0600)
        os.replace(tmp, _DIR / f"{replay.key}.pkl")
        tmp = None
    except OSError:
        pass
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass


class Replay:
    """cvxpy's compiled map of one DPP problem for Clarabel, applied without cvxpy.

    Made by :meth:`capture` from a problem cvxpy has just solved; :meth:`solve` takes the
    parameters' values by name and returns cvxpy's status and the variables' values by name.

    Parameters
    ----------
    key : str
        Its :func:`cache_key`.
    layout : list of (str, int, int)
        ``(name, column, size)`` of each parameter in the parameter vector (the constant 1 last).
    nonneg : frozenset of str
        The parameters declared nonneg.
    reduced_mat : scipy.sparse matrix
        cvxpy's ``ReducedMat.reduced_mat``: times the parameter vector, the values of ``[A | b]``.
    index : tuple
        cvxpy's ``problem_data_index``: ``(indices, indptr, shape)`` of the CSC ``[A | b]``.
    q : ndarray
        The objective's ``c`` (constant).
    cones : dict
        ``{"zero": int, "nonneg": int, "psd": [dims]}`` in cvxpy's order.
    reads : dict
        name -> (indices into Clarabel's ``x``, shape) of each variable's value.
    settings : dict
        Clarabel's settings, as cvxpy sets them.
    """

    def __init__(self, key: str, layout: list, nonneg: frozenset, reduced_mat, index: tuple, q: np.ndarray,
                 cones: dict, reads: dict, settings: dict):
        self.key = key
        self.layout = layout          # [(name, col, size)] of the parameter vector (the constant 1 last)
        self.nonneg = nonneg          # parameters declared nonneg (cvxpy refuses a negative value)
        self.reduced_mat = reduced_mat
        self.index = index            # (indices, indptr, shape) of the CSC matrix [A | b]
        self.q = q                    # the objective's c (constant: it has no parameter)
        self.cones = cones            # {"zero": int, "nonneg": int, "psd": [dims]}
        self.reads = reads            # name -> (indices into x, shape) of each variable's value
        self.settings = settings      # Clarabel's settings, as cvxpy sets them
        self.size = int(sum(size for _, _, size in layout)) + 1

    # -- the data -----------------------------------------------------------------------------

    def param_vec(self, values: dict) -> np.ndarray | None:
        """cvxpy's ``canonInterface.get_parameter_vector``: each value flattened in Fortran order
        at its column, 1 at the constant's.

        Parameters
        ----------
        values : dict
            name -> value of every parameter of the layout.

        Returns
        -------
        ndarray or None
            The parameter vector; None when a nonneg parameter is negative (cvxpy raises).
        """
        vec = np.zeros(self.size)
        for name, col, size in self.layout:
            v = np.array(values[name], dtype=float)
            if name in self.nonneg and np.any(v < 0):
                return None
            vec[col:col + size] = v.flatten(order="F")
        vec[-1] = 1.0
        return vec

    def data(self, vec: np.ndarray) -> tuple:
        """``(A, b)`` as cvxpy hands them to Clarabel (``ReducedMat.get_matrix_from_tensor``,
        then ``ConicSolver.apply``'s ``-A``).

        Parameters
        ----------
        vec : ndarray
            The parameter vector (:meth:`param_vec`).

        Returns
        -------
        (scipy.sparse.csc_array, ndarray)
            ``A`` and ``b`` of Clarabel's ``A x + s = b``.
        """
        import scipy.sparse as sp

        flat = self.reduced_mat @ vec
        indices, indptr, shape = self.index
        M = sp.csc_array((flat, indices, indptr), shape=shape)
        A = M[:, :-1].tocsc()
        b = np.squeeze(M[:, [-1]].toarray().flatten())
        return -A, np.atleast_1d(b)

    def _solver(self, A, b):
        import clarabel
        import scipy.sparse as sp

        nvars = self.q.size
        P = sp.triu(sp.csc_array((nvars, nvars))).tocsc()
        cones = []
        if self.cones["zero"] > 0:
            cones.append(clarabel.ZeroConeT(self.cones["zero"]))
        if self.cones["nonneg"] > 0:
            cones.append(clarabel.NonnegativeConeT(self.cones["nonneg"]))
        for dim in self.cones["psd"]:
            cones.append(clarabel.PSDTriangleConeT(dim))
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        for k, v in self.settings.items():
            setattr(settings, k, v)
        return clarabel.DefaultSolver(P, self.q, A, b, cones, settings)

    # -- solving ------------------------------------------------------------------------------

    def solve(self, values: dict) -> tuple | None:
        """Solve at the parameters ``values`` (name -> value).

        Parameters
        ----------
        values : dict
            Every parameter of the layout.

        Returns
        -------
        (str, dict or None) or None
            cvxpy's status and the variables' values (None when cvxpy would have none); None
            where cvxpy would raise (a negative nonneg parameter, a "solver_error" status): the
            caller then solves with cvxpy.
        """
        vec = self.param_vec(values)
        if vec is None:
            return None
        A, b = self.data(vec)
        res = self._solver(A, b).solve()
        status = CVXPY_STATUS.get(str(res.status))
        if status is None:
            return None
        if status not in _SOLUTION_PRESENT:
            return status, None
        x = np.asarray(res.x, dtype=float)
        return status, {name: x[idx].reshape(shape) for name, (idx, shape) in self.reads.items()}

    @classmethod
    def capture(cls, key: str, prob, params: dict, variables: dict, settings: dict) -> Replay | None:
        """The replay of ``prob`` (a cvxpy Problem solved just now by Clarabel with ``settings``,
        at its parameters' current values), or None when it cannot be replayed exactly.

        Checked before it is returned: its data at the current parameters are cvxpy's, bit for
        bit (``prob.get_problem_data``), and its solve gives cvxpy's status and the same
        variable values, bit for bit.

        Parameters
        ----------
        key : str
            Its :func:`cache_key`.
        prob : cvxpy.Problem
            Solved by Clarabel (a DPP problem with no quadratic term).
        params : dict
            name -> cvxpy.Parameter, every parameter of ``prob``.
        variables : dict
            name -> cvxpy.Variable, the variables to read.
        settings : dict
            The solver options of the solve.

        Returns
        -------
        Replay or None
        """
        try:
            return cls._capture(key, prob, params, variables, settings)
        except (AttributeError, KeyError, IndexError, TypeError, ValueError):   # cvxpy's internals
            return None                                                      # moved: cvxpy solves

    @classmethod
    def _capture(cls, key, prob, params, variables, settings):
        import cvxpy as cp

        if prob.status not in _SOLUTION_PRESENT:
            return None
        want = {name: np.array(v.value, dtype=float) for name, v in variables.items()}
        status = prob.status
        data, chain, _ = prob.get_problem_data(cp.CLARABEL)
        pp = prob._cache.param_prog
        if pp is None or getattr(pp, "P", None) is not None or getattr(pp, "lb_tensor", None) is not None \
                or getattr(pp, "ub_tensor", None) is not None:
            return None
        if [type(r).__name__ for r in chain.reductions][-1] != "CLARABEL" or set(data) - {
                "param_prob", "dims", "c", "A", "b", "lower_bounds", "upper_bounds"}:
            return None
        if data.get("lower_bounds") is not None or data.get("upper_bounds") is not None:
            return None
        ra = pp.reduced_A
        if ra.mapping_nonzero is not None or ra.problem_data_index is None:
            return None
        q_tensor = pp.q
        if q_tensor[:, :-1].nnz != 0:        # the objective must not depend on the parameters
            return None
        dims = pp.cone_dims
        if dims.soc or dims.exp or dims.p3d or dims.pnd:
            return None
        by_id = {p.id: name for name, p in params.items()}
        layout = []
        for pid, col in sorted(pp.param_id_to_col.items(), key=lambda kv: kv[1]):
            if pid == -1:                    # lo.CONSTANT_ID: the last column
                if col != pp.total_param_size:
                    return None
                continue
            if pid not in by_id or pp.param_id_to_size[pid] != int(np.prod(params[by_id[pid]].shape, dtype=int)):
                return None
            layout.append((by_id[pid], int(col), int(pp.param_id_to_size[pid])))
        if len(layout) != len(params):
            return None
        nonneg = frozenset(name for name, p in params.items() if p.attributes.get("nonneg"))
        q = np.asarray(data["c"], dtype=float).copy()
        rep = cls(key, layout, nonneg, ra.reduced_mat, tuple(ra.problem_data_index), q,
                  {"zero": int(dims.zero), "nonneg": int(dims.nonneg), "psd": [int(d) for d in dims.psd]},
                  {}, dict(settings))
        # the data, bit for bit
        vec = rep.param_vec({name: p.value for name, p in params.items()})
        A, b = rep.data(vec)
        A0, b0 = data["A"], np.asarray(data["b"])
        if not (A.shape == A0.shape and np.array_equal(A.indptr, A0.indptr) and np.array_equal(A.indices, A0.indices)
                and A.data.tobytes() == np.asarray(A0.data).tobytes() and b.tobytes() == b0.tobytes()
                and b.dtype == b0.dtype):
            return None
        # where cvxpy reads each variable in x: the one entry of x equal to each of its numbers
        # (an entry cvxpy copies; a number found at no place or at two places: no replay)
        res = rep._solver(A, b).solve()
        if CVXPY_STATUS.get(str(res.status)) != status:
            return None
        x = np.asarray(res.x, dtype=float)
        reads = {}
        for name, v in want.items():
            idx = np.empty(v.size, dtype=np.int64)
            for k, val in enumerate(v.flat):
                hit = np.flatnonzero(x == val)
                if hit.size != 1:
                    return None
                idx[k] = hit[0]
            if x[idx].reshape(v.shape).tobytes() != v.tobytes():
                return None
            reads[name] = (idx, v.shape)
        rep.reads = reads
        return rep
