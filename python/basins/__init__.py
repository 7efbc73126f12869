"""basins: basins of attraction of mechanically stable packings of frictionless disks.

The same library as the ``basins`` command line and the explorer (a Rust
crate), called directly, with numpy arrays in and out:

>>> import basins
>>> scene = basins.Scene(width=16, height=16)   # the paper's Fig. 2 slice, default protocol
>>> m = basins.map(scene, backend="cpu")
>>> m.microstate.shape
(16, 16)

Engines run without the GIL; Ctrl-C raises ``KeyboardInterrupt`` within a
fraction of a second (records files keep what finished); ``progress=True``
shows a tqdm bar when tqdm is installed, or pass a callable
``progress(done, total)``. Bad values raise ``ValueError`` with the
library's message, a missing GPU ``basins.GpuError``.

``docs/model.md`` in the repository is the physics contract; ``docs/python.md``
describes this package.
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _basins
from ._basins import GpuError, Protocol, Scene

__all__ = [
    "DEFAULTS",
    "MAP_COLUMNS",
    "MAP_COLUMN_TABLE",
    "BasinMap",
    "Continuation",
    "CensusReport",
    "GammaFit",
    "GpuError",
    "MapDiff",
    "Measures",
    "PackingCount",
    "Profile",
    "Protocol",
    "Richness",
    "Runs",
    "Scene",
    "Share",
    "UncertaintyReport",
    "census",
    "continuation",
    "diff",
    "map",
    "measures",
    "run",
    "uncertainty",
]

__version__ = _basins.VERSION

PathLike = Union[str, "os.PathLike[str]"]
Progress = Union[None, bool, Callable[[int, int], Any]]

PRESETS: Tuple[str, ...] = tuple(_basins._choices("preset"))
BACKENDS: Tuple[str, ...] = tuple(_basins._choices("backend"))

#: Every keyword default of the public functions, by function, as the
#: library defines it (never restated here); ``None`` where the library
#: computes it from other arguments (``uncertainty``'s ``eps``).
DEFAULTS: Dict[str, Dict[str, Any]] = _basins._defaults()
_D = DEFAULTS

#: The columns of the CSV ``basins map --data`` writes, in order, from the
#: library's table: each is an array of the same name on a :class:`BasinMap`
#: (``fx{i}``, ``fy{i}`` follow them in the CSV: ``final_positions``).
#: ``MAP_COLUMN_TABLE`` has each column's type, unit, scope and meaning.
MAP_COLUMN_TABLE: Tuple[Dict[str, str], ...] = tuple(_basins._map_columns())
MAP_COLUMNS: Tuple[str, ...] = tuple(c["name"] for c in MAP_COLUMN_TABLE)
# What a map holds besides the CSV's columns.
_MAP_EXTRAS = ("filled", "finished", "final_positions", "starts")


class _TextBar:
    """A progress line on stderr, for progress=True without tqdm."""

    def __init__(self, total: int, desc: str) -> None:
        self.total, self.desc, self.n, self._last = total, desc, 0, -1

    def update(self, k: int) -> None:
        self.n += k
        percent = 100 * self.n // max(self.total, 1)
        if percent != self._last:
            self._last = percent
            print(f"\r{self.desc}: {self.n}/{self.total} ({percent}%)", end="", file=sys.stderr)

    def close(self) -> None:
        print(file=sys.stderr)


def _progress(progress: Progress, total: int, desc: str):
    """The engine's increment callback and a closer, for a progress argument."""
    if progress is None or progress is False:
        return None, lambda: None
    if progress is True:
        try:
            from tqdm.auto import tqdm

            bar = tqdm(total=total, desc=desc, unit="runs")
        except ImportError:
            bar = _TextBar(total, desc)
        return bar.update, bar.close
    if not callable(progress):
        raise TypeError("progress must be None, True, False or a callable progress(done, total)")
    done = [0]

    def tick(k: int) -> None:
        done[0] += k
        progress(done[0], total)

    return tick, lambda: None


def _run(progress: Progress, total: int, desc: str, call: Callable[[Any], Any]):
    tick, close = _progress(progress, total, desc)
    try:
        return call(tick)
    finally:
        close()


def _path(p: Optional[PathLike]) -> Optional[str]:
    return None if p is None else os.fspath(p)


# ---------------------------------------------------------------- maps


class BasinMap:
    """A microstate basin map: every pixel of a scene's slice, run and classified.

    Every column of the CSV of ``basins map --data`` (:data:`MAP_COLUMNS`,
    the library's one table) is an array of the same name and shape
    ``(height, width)``, row 0 at the top (the top of the box, as in the
    figure), holding what the CSV holds for that pixel: integers are -1,
    reals NaN and flags False where the CSV's field is empty.

    Attributes:
        scene: the :class:`Scene` that was run.
        col, row: the pixel's place (int64); x0, y0: the free disk's start (float64).
        microstate, packing, polarization, permutation: catalogue numbers (int64).
        status: the finder's end state by name (``"jammed"``, ``"relax-failed"``,
            ..., ``"not-run"``).
        phi_j, v_per_n: packing fraction and energy per disk at the end (float64).
        md_steps, comp_steps: cost of each run (int64; ``compression_steps``
            is another name of ``comp_steps``).
        n_rattlers: rattlers of the final packing (int64).
        determined: whether all nudged copies reached one final configuration
            (bool; False also where that is unknown: a map made without nudges,
            a pixel filled by boundary refinement or not run, where
            ``outcomes`` is -1).
        outcomes: distinct final configurations among the nudged copies
            (int64, -1 where unknown).
        computed: the pixel was run (bool); with ``refine="boundary"`` the
            others were filled from their tile's border.
        filled: filled from its tile's border (bool).
        finished: the pixel has a result (False only after an interrupt).
        final_positions: shape ``(height, width, N, 2)``: the CSV's ``fx{i}``, ``fy{i}``.
        starts: the free disk's start, shape ``(height, width, 2)``.
        engine, precision, elapsed_s: what ran, in which precision, how long.
    """

    col: np.ndarray
    row: np.ndarray
    x0: np.ndarray
    y0: np.ndarray
    microstate: np.ndarray
    packing: np.ndarray
    polarization: np.ndarray
    permutation: np.ndarray
    status: np.ndarray
    phi_j: np.ndarray
    v_per_n: np.ndarray
    md_steps: np.ndarray
    comp_steps: np.ndarray
    n_rattlers: np.ndarray
    determined: np.ndarray
    outcomes: np.ndarray
    computed: np.ndarray
    filled: np.ndarray
    finished: np.ndarray
    final_positions: np.ndarray
    starts: np.ndarray

    def __init__(self, raw: "_basins.Map") -> None:
        self._raw = raw
        self._load()

    def _load(self) -> None:
        raw = self._raw
        arrays = raw.arrays()
        scene = raw.scene
        shape = (scene.height, scene.width)
        arrays["status"] = np.array(arrays["status"], dtype=str).reshape(shape)
        for name, value in arrays.items():
            value.setflags(write=False)
            setattr(self, name, value)
        self.scene: Scene = scene
        self.engine: str = raw.engine
        self.precision: str = raw.precision
        self.elapsed_s: float = raw.elapsed_s

    @property
    def shape(self) -> Tuple[int, int]:
        return (self.scene.height, self.scene.width)

    @property
    def compression_steps(self) -> np.ndarray:
        """The CSV's ``comp_steps`` (its name before the arrays took the CSV's)."""
        return self.comp_steps

    def arrays(self) -> Dict[str, np.ndarray]:
        """Every array by name, for ``numpy.savez(path, **m.arrays())``: the
        CSV's columns (:data:`MAP_COLUMNS`), then ``filled``, ``finished``,
        ``final_positions`` and ``starts``."""
        return {n: getattr(self, n) for n in MAP_COLUMNS + _MAP_EXTRAS}

    def summary(self) -> Dict[str, Any]:
        """The counts ``basins map`` prints (pixels, MS, microstates, packings, ...)."""
        return json.loads(self._raw.summary_json())

    def catalogue(self) -> Dict[str, Any]:
        """The packing catalogue the numbers refer to (its JSON, as a dict)."""
        return json.loads(self._raw.catalogue_json())

    def csv(self) -> str:
        """The CSV text ``basins map --data`` writes for this map."""
        return self._raw.csv()

    def to_csv(self, path: PathLike) -> None:
        """Write exactly what ``basins map --data PATH`` writes."""
        self._raw.write_csv(os.fspath(path))

    def to_png(self, path: PathLike, scale: Optional[int] = None) -> None:
        """Write exactly what ``basins map -o PATH`` writes (scale: PNG pixels per map pixel)."""
        self._raw.write_png(os.fspath(path), scale)

    def measures(self, box_side: int = _D["measures"]["box_side"]) -> "Measures":
        """Boundary fraction and basin entropies (:func:`measures`)."""
        return measures(self, box_side)

    def __getstate__(self) -> Dict[str, Any]:
        return {"raw": self._raw}

    def __setstate__(self, state: Dict[str, Any]) -> None:
        self._raw = state["raw"]
        self._load()

    def __repr__(self) -> str:
        s = self.summary()
        return (
            f"<basins.BasinMap {self.scene.width}x{self.scene.height} '{self.scene.title}': "
            f"{s['microstates']} microstates of {s['packings']} packings, "
            f"{s['unstable']} unstable, {s['failed']} failed; {self.engine}>"
        )


def map(
    scene: Optional[Scene] = None,
    *,
    nudges: Optional[int] = None,
    refine: str = _D["map"]["refine"],
    backend: str = _D["map"]["backend"],
    precision: str = _D["map"]["precision"],
    threads: Optional[int] = None,
    cpu_lanes: str = _D["map"]["cpu_lanes"],
    catalogue: Optional[PathLike] = None,
    records: Optional[PathLike] = None,
    batch: int = _D["map"]["batch"],
    progress: Progress = None,
) -> BasinMap:
    """Compute a microstate basin map, as ``basins map`` does.

    Args:
        scene: the slice (default: the paper's Fig. 2 slice, ``Scene()``).
        nudges: run K nudged copies of every start (docs/determinacy.md);
            default: the scene's.
        refine: ``"full"`` runs every pixel; ``"boundary"`` runs tile borders
            and fills a tile whose border agrees.
        backend: ``"auto"``, ``"cpu"`` or ``"gpu"``.
        precision: the GPU kernel's ``"f64"`` or ``"f32"`` (the CPU engine is f64).
        threads: CPU threads (default: every core).
        cpu_lanes: the CPU engine's SIMD lanes (every kind gives the same bits).
        catalogue: a packing catalogue (JSON) loaded if present and saved
            after, so that maps and censuses share numbers.
        records: a JSON-lines file every finished batch is appended to; the
            same call after an interrupt resumes from it.
        batch: pixels per engine batch with records.
        progress: True for a progress bar, or a callable ``progress(done, total)``.
    """
    scene = Scene() if scene is None else scene
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a basins.Scene, got {type(scene).__name__}")
    k = scene.nudges if nudges is None else nudges
    total = scene.width * scene.height * (k + 1)
    raw = _run(
        progress,
        total,
        "map",
        lambda tick: _basins.map(
            scene,
            nudges=nudges,
            refine=refine,
            backend=backend,
            precision=precision,
            threads=threads,
            cpu_lanes=cpu_lanes,
            catalogue=_path(catalogue),
            records=_path(records),
            batch=batch,
            progress=tick,
        ),
    )
    return BasinMap(raw)


# ---------------------------------------------------------------- measures


@dataclass(frozen=True)
class Measures:
    """Basin boundary measures of a map in boxes of ``box_side`` pixels
    (Daza et al.'s basin entropy): ``s_b`` over every box, ``s_bb`` over the
    boxes on a boundary, and the share of boxes on a boundary."""

    box_side: int
    boxes: int
    boundary_boxes: int
    boundary_fraction: float
    boundary_pixels: float
    s_b: float
    s_bb: float
    outcomes: int

    @property
    def fractal_by_log2(self) -> bool:
        """``s_bb > ln 2``: Daza et al.'s sufficient test for a fractal boundary."""
        return self.s_bb > float(np.log(2.0))


def measures(m: BasinMap, box_side: int = _D["measures"]["box_side"]) -> Measures:
    """Boundary fraction, ``S_b`` and ``S_bb`` of a map, as ``basins map`` prints them."""
    if not isinstance(m, BasinMap):
        raise TypeError("measures() takes a basins.BasinMap")
    return Measures(**json.loads(m._raw.measures_json(box_side)))


@dataclass(frozen=True)
class UncertaintyReport:
    """The uncertainty exponent study of a slice (``basins measure``).

    ``eps`` and ``uncertain_fraction`` are the perturbation sizes and the share
    of starts whose outcome a nudge of that size changes; ``alpha`` is the fitted
    exponent of ``f(eps) ~ eps^alpha`` (``None`` without a fit) with its
    standard error; ``alpha_above_floor`` fits ``f - f_0`` above the map's
    round-off floor. ``report`` is the whole JSON ``basins measure`` writes.
    """

    eps: np.ndarray
    uncertain_fraction: np.ndarray
    alpha: Optional[float]
    alpha_se: Optional[float]
    alpha_above_floor: Optional[float]
    measures: Measures
    report: Dict[str, Any] = field(repr=False)


def uncertainty(
    scene: Scene,
    *,
    eps: Optional[Sequence[float]] = _D["uncertainty"]["eps"],
    directions: int = _D["uncertainty"]["directions"],
    box_side: int = _D["uncertainty"]["box_side"],
    backend: str = _D["uncertainty"]["backend"],
    precision: str = _D["uncertainty"]["precision"],
    threads: Optional[int] = None,
    cpu_lanes: str = _D["uncertainty"]["cpu_lanes"],
    progress: Progress = None,
) -> UncertaintyReport:
    """The uncertainty exponent of a slice, as ``basins measure`` computes it:
    the map, then ``directions`` nudges of the free disk at every size in
    ``eps`` (default: the library's for the scene's pixel, 1e-15 ... 1e-3
    below half a pixel, and a pixel)."""
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a basins.Scene, got {type(scene).__name__}")
    # eps=None goes to the library, which picks the sizes; their number
    # here only sizes the progress bar.
    n_eps = len(eps) if eps is not None else len(_basins._default_eps(scene))
    total = scene.width * scene.height * ((scene.nudges + 1) + n_eps * directions)
    text = _run(
        progress,
        total,
        "uncertainty",
        lambda tick: _basins.uncertainty(
            scene,
            eps=None if eps is None else [float(e) for e in eps],
            directions=directions,
            box_side=box_side,
            backend=backend,
            precision=precision,
            threads=threads,
            cpu_lanes=cpu_lanes,
            progress=tick,
        ),
    )
    r = json.loads(text)
    fit = r.get("fit") or {}
    above = r.get("fit_above_floor") or {}
    return UncertaintyReport(
        eps=np.array([p["eps"] for p in r["points"]], dtype=float),
        uncertain_fraction=np.array([p["uncertain"]["fraction"] for p in r["points"]], dtype=float),
        alpha=fit.get("alpha"),
        alpha_se=fit.get("alpha_se"),
        alpha_above_floor=above.get("alpha"),
        measures=Measures(**r["entropy"]),
        report=r,
    )


# ---------------------------------------------------------------- diffs


@dataclass(frozen=True)
class Share:
    """``count`` of ``of`` with its fraction and 95% (Wilson) interval."""

    count: int
    of: int
    fraction: float
    ci95: Tuple[float, float]

    @staticmethod
    def _of(d: Optional[Dict[str, Any]]) -> Optional["Share"]:
        if d is None:
            return None
        return Share(d["count"], d["of"], d["fraction"], tuple(d["ci95"]))


class MapDiff:
    """Two maps of one slice compared by final configuration (``basins diff``).

    ``classes`` has shape ``(height, width)``: ``"unchanged"``,
    ``"changed-determined"`` (protocol dependence), ``"changed-undetermined"``
    (round-off), ``"changed-unknown"`` (a map without nudges) or
    ``"not-compared"``. The counts are :class:`Share` values.
    """

    def __init__(self, raw: "_basins.Diff") -> None:
        self._raw = raw
        d = json.loads(raw.json())
        self.a: str = d["a"]
        self.b: str = d["b"]
        self.width: int = d["width"]
        self.height: int = d["height"]
        self.compared: int = d["compared"]
        self.unchanged = Share._of(d["unchanged"])
        self.changed = Share._of(d["changed"])
        self.changed_determined = Share._of(d["changed_determined"])
        self.changed_undetermined = Share._of(d["changed_undetermined"])
        self.changed_unknown = Share._of(d["changed_unknown"])
        self.determined_in_both: Optional[int] = d["determined_in_both"]
        self.classes = np.array(raw.classes(), dtype=str).reshape(self.height, self.width)

    def to_json(self, path: PathLike) -> None:
        """Write what ``basins diff --json`` writes."""
        self._raw.save_json(os.fspath(path))

    def to_png(self, path: PathLike, scale: Optional[int] = None) -> None:
        """Write what ``basins diff -o`` writes."""
        self._raw.write_png(os.fspath(path), scale)

    def __str__(self) -> str:
        return self._raw.text()

    def __repr__(self) -> str:
        return f"<basins.MapDiff {self.a} vs {self.b}: {self.changed.count} of {self.compared} changed>"


def diff(a: Union[BasinMap, PathLike], b: Union[BasinMap, PathLike]) -> MapDiff:
    """Compare two maps of one slice (BasinMap objects or CSV paths)."""

    def side(x: Any) -> Any:
        if isinstance(x, BasinMap):
            return x._raw
        if isinstance(x, (str, os.PathLike)):
            return os.fspath(x)
        raise TypeError("diff() takes two basins.BasinMap objects or CSV paths")

    return MapDiff(_basins.diff(side(a), side(b)))


# ---------------------------------------------------------------- continuation


class Continuation:
    """A scene's map at every value of one protocol field, under one catalogue
    (``basins continue``): a microstate keeps its number and colour across
    the series.

    Attributes:
        field: the varied protocol field; values: its values (float64), in
            the order given.
        maps: one :class:`BasinMap` per value.
        fractions: the rows of ``fractions.csv`` as arrays by column
            (``index``, the field's name, ``band``, ``id``, ``count``,
            ``fraction``, ``ci_lo``, ``ci_hi``), plus ``matrix`` (values x
            bands) and ``bands`` (their names) for a stacked plot.
        tipping: the matrices between neighbouring values, each a dict with
            ``from``, ``to`` (value indices), ``classes`` (names), ``counts``
            (int64), ``fraction`` (rows sum to 1; NaN rows for a state not
            met at ``from``), ``counted``, ``undetermined``, ``not_run``.
    """

    def __init__(self, raw: "_basins.Continuation") -> None:
        self._raw = raw
        self.field: str = raw.field
        self.values = np.asarray(raw.values, dtype=float)
        self.maps: List[BasinMap] = [BasinMap(m) for m in raw.maps()]
        self.fractions: Dict[str, Any] = dict(raw.fractions())
        self.tipping: List[Dict[str, Any]] = list(raw.tipping())

    def tipping_between(self, a: int, b: int) -> Dict[str, Any]:
        """The tipping matrix from value index ``a`` to ``b``."""
        return self._raw.tipping(a, b)[0]

    def fractions_csv(self) -> str:
        """The text of ``fractions.csv``."""
        return self._raw.fractions_csv()

    def catalogue(self) -> Dict[str, Any]:
        """The series' one catalogue (as ``catalogue.json``)."""
        return json.loads(self._raw.catalogue_json())

    def write_movie(self, path: PathLike, frame_ms: int = 1200, scale: Optional[int] = None) -> None:
        """Write the movie ``basins continue --movie`` writes (.apng or .gif)."""
        self._raw.write_movie(os.fspath(path), frame_ms, scale)


def continuation(
    scene: Optional[Scene] = None,
    field: str = "b_tilde",
    values: Sequence[float] = (0.01, 0.1, 1.0, 10.0),
    *,
    nudges: Optional[int] = None,
    refine: str = _D["map"]["refine"],
    backend: str = _D["map"]["backend"],
    precision: str = _D["map"]["precision"],
    threads: Optional[int] = None,
    cpu_lanes: str = _D["map"]["cpu_lanes"],
    records: Optional[PathLike] = None,
    batch: int = _D["map"]["batch"],
    progress: Progress = None,
) -> Continuation:
    """Run the scene's slice at every value of one protocol field, as
    ``basins continue`` does: one catalogue across the series, its basin
    fractions and tipping matrices.

    Args:
        scene: the slice (default: the paper's Fig. 2 slice, ``Scene()``).
        field: any field of ``Protocol.fields()``.
        values: the field's values (the numbering does not depend on their order).
        records: a folder of one records file per value; the same call after
            an interrupt resumes from it.
        The other arguments are :func:`map`'s.
    """
    scene = Scene() if scene is None else scene
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a basins.Scene, got {type(scene).__name__}")
    values = [float(v) for v in values]
    k = scene.nudges if nudges is None else nudges
    total = len(values) * scene.width * scene.height * (k + 1)
    raw = _run(
        progress,
        total,
        "continuation",
        lambda tick: _basins.continuation(
            scene,
            field,
            values,
            nudges=nudges,
            refine=refine,
            backend=backend,
            precision=precision,
            threads=threads,
            cpu_lanes=cpu_lanes,
            records=_path(records),
            batch=batch,
            progress=tick,
        ),
    )
    return Continuation(raw)


# ---------------------------------------------------------------- censuses


@dataclass(frozen=True)
class GammaFit:
    """The Gamma law fitted to a basin profile: mean, shape ``k`` and scale
    ``theta``, and the standard errors of ``ln k`` and ``ln theta`` from the
    runs' sampling (``None`` with too few runs)."""

    mean: float
    k: float
    theta: float
    log_errors: Optional[Tuple[float, float]] = None

    @staticmethod
    def _of(d: Dict[str, Any]) -> "GammaFit":
        e = d.get("log_errors")
        return GammaFit(
            mean=d["mean"], k=d["k"], theta=d["theta"], log_errors=None if e is None else (e[0], e[1])
        )


@dataclass(frozen=True)
class Profile:
    """A basin profile over logarithmic bins of the distance ``l`` of start
    to final packing: ``s`` is ``S_n(l)`` (a density, ``int S_n dl = P_n``),
    ``f`` is ``f_n(l)`` with its Poisson error ``f_err``; ``edges`` has one
    more entry than the others; ``centres`` are the bins' geometric centres."""

    edges: np.ndarray
    counts: np.ndarray
    s: np.ndarray
    f: np.ndarray
    f_err: np.ndarray
    moments: np.ndarray
    gamma: Optional[GammaFit]

    @property
    def centres(self) -> np.ndarray:
        return np.sqrt(self.edges[:-1] * self.edges[1:])

    @staticmethod
    def _of(d: Dict[str, Any]) -> "Profile":
        arr = lambda k: np.array([np.nan if v is None else v for v in d[k]], dtype=float)  # noqa: E731
        g = d.get("gamma")
        return Profile(
            edges=arr("edges"),
            counts=arr("counts"),
            s=arr("s"),
            f=arr("f"),
            f_err=arr("f_err"),
            moments=arr("moments"),
            gamma=None if g is None else GammaFit._of(g),
        )


@dataclass(frozen=True)
class PackingCount:
    """One distinct packing as a census saw it: catalogue ``id``, ``count``,
    ``P_n`` (``fraction``) with its 95% Wilson interval, ``phi_j``,
    rattlers, polarizations seen and by symmetry, microstates seen, its
    profile, and (with nudges) how many of its starts round-off decides."""

    id: int
    count: int
    fraction: float
    fraction_ci: Tuple[float, float]
    phi_j: float
    rattlers: int
    polarizations: int
    polarizations_total: int
    microstates_seen: int
    profile: Profile
    undetermined: Optional[int]


@dataclass(frozen=True)
class Richness:
    """Chao1 and Good-Turing on the packings' counts: the number of distinct
    packings the sample predicts (with a 95% interval) and the chance that
    one more MS start finds a new one."""

    observed: int
    samples: int
    singletons: int
    doubletons: int
    chao1: float
    chao1_ci95: Tuple[float, float]
    unseen_mass: float


class CensusReport:
    """A census (Method 2), holding what ``basins census --json`` writes.

    Attributes mirror the JSON's keys: ``n``, ``sizes``, ``seed``,
    ``samples``, ``protocol`` (a :class:`Protocol`), ``backend``,
    ``distinct_packings`` (:class:`PackingCount`, most probable first),
    ``microstates_seen``, ``microstates_by_formula``, ``unstable``,
    ``failed``, ``failed_by_status``, ``average_profile`` (``S(l)``),
    ``richness`` (Chao1), ``estimates`` (every richness estimator by
    name), ``accumulation`` (rows of MS samples and packings seen),
    ``undetermined``, ``unstable_states``,
    ``creeping`` (end states still creeping, and of them counted MS),
    ``spectra`` (the spectrum tolerance, the largest spread of one
    packing and the closest distinct pairs), ``average_profile.gamma``
    (with ``log_errors``), ``mean_md_steps``, ``elapsed_s``, ... ``P_n`` is
    ``report.probabilities`` (an array in that order).
    """

    def __init__(self, raw: "_basins.Census") -> None:
        self._raw = raw
        d = json.loads(raw.json())
        self.json: Dict[str, Any] = d
        self.n: int = d["n"]
        self.sizes: str = d["sizes"]
        self.seed: int = d["seed"]
        self.samples: int = d["samples"]
        self.protocol = Protocol(**d["protocol"])
        self.protocol_description: str = d["protocol_description"]
        self.backend: str = d["backend"]
        self.distinct_packings: List[PackingCount] = [
            PackingCount(
                id=p["id"],
                count=p["count"],
                fraction=p["fraction"],
                fraction_ci=tuple(p["fraction_ci"]),
                phi_j=p["phi_j"],
                rattlers=p["rattlers"],
                polarizations=p["polarizations"],
                polarizations_total=p["polarizations_total"],
                microstates_seen=p["microstates_seen"],
                profile=Profile._of(p["profile"]),
                undetermined=p.get("undetermined"),
            )
            for p in d["distinct_packings"]
        ]
        self.microstates_seen: int = d["microstates_seen"]
        self.microstates_by_formula: float = d["microstates_by_formula"]
        self.unstable: int = d["unstable"]
        self.failed: int = d["failed"]
        self.failed_by_status: Dict[str, int] = d["failed_by_status"]
        self.average_profile = Profile._of(d["average_profile"])
        self.distance_without_rattlers: bool = d["distance_without_rattlers"]
        self.mean_md_steps: float = d["mean_md_steps"]
        self.mean_compression_steps: float = d["mean_compression_steps"]
        self.elapsed_s: float = d["elapsed_s"]
        self.precision: str = d["precision"]
        self.expected_error: str = d["expected_error"]
        self.nudges: int = d["nudges"]
        self.undetermined = Share._of(d.get("undetermined"))
        r = d.get("richness")
        self.richness: Optional[Richness] = None
        if r is not None:
            self.richness = Richness(**{**r, "chao1_ci95": tuple(r["chao1_ci95"])})
        self.unstable_states: List[Dict[str, Any]] = d.get("unstable_states", [])
        # Jammed end states still creeping, and how many of them were
        # counted as MS packings; the spectrum tolerance and its gap.
        c = d.get("creeping", [0, 0])
        self.creeping: Tuple[int, int] = (c[0], c[1])
        self.spectra: Optional[Dict[str, Any]] = d.get("spectra")
        # Every richness estimator (iChao1, ACE, jackknives, the curve's
        # Michaelis-Menten asymptote) by name, and the accumulation curve
        # as rows (MS samples, distinct packings seen).
        e = d.get("estimates") or {}
        self.estimates: Dict[str, float] = {k: v for k, v in e.get("values", [])}
        self.accumulation: np.ndarray = np.array(
            d.get("accumulation", []), dtype=np.int64
        ).reshape(-1, 2)

    @property
    def probabilities(self) -> np.ndarray:
        """``P_n`` of every packing found, most probable first."""
        return np.array([p.fraction for p in self.distinct_packings])

    @property
    def intervals(self) -> np.ndarray:
        """95% intervals of ``P_n``, shape (packings, 2)."""
        return np.array([p.fraction_ci for p in self.distinct_packings]).reshape(-1, 2)

    def to_json(self, path: PathLike) -> None:
        """Write exactly what ``basins census --json PATH`` writes."""
        self._raw.save_json(os.fspath(path))

    def __str__(self) -> str:
        return self._raw.text()

    def __repr__(self) -> str:
        return (
            f"<basins.CensusReport N = {self.n} {self.sizes}, {self.samples} samples: "
            f"{len(self.distinct_packings)} packings, {self.unstable} unstable, {self.failed} failed>"
        )

    def __getstate__(self) -> Dict[str, Any]:
        return {"raw": self._raw}

    def __setstate__(self, state: Dict[str, Any]) -> None:
        self.__init__(state["raw"])


def census(
    n: int,
    sizes: str,
    samples: int,
    *,
    seed: int = _D["census"]["seed"],
    protocol: Optional[Protocol] = None,
    preset: Optional[str] = None,
    nudges: int = 0,
    records: Optional[PathLike] = None,
    batch: int = _D["census"]["batch"],
    catalogue: Optional[PathLike] = None,
    bins: int = _D["census"]["bins"],
    exclude_rattlers: bool = _D["census"]["exclude_rattlers"],
    backend: str = _D["census"]["backend"],
    precision: str = _D["census"]["precision"],
    threads: Optional[int] = None,
    cpu_lanes: str = _D["census"]["cpu_lanes"],
    progress: Progress = None,
    **fields: Any,
) -> CensusReport:
    """Count distinct packings and microstates from uniform random starts
    (Method 2), as ``basins census`` does.

    Args:
        n, sizes: the system (``"mono"`` or ``"bi"``).
        samples: starts; every one has its own random stream, so the first
            K of a census are the census of K.
        seed: the streams' seed (default: the library's, as the CLI's).
        protocol: a :class:`Protocol` (default: ``standard``, the default
            protocol); ``preset`` and any protocol field of
            ``Protocol.fields()`` (``b_tilde=0.1``, ...) apply on top of it.
        nudges: K nudged copies of every start, to report the share
            round-off decides.
        records: a JSON-lines file every finished batch is appended to; the
            same call after an interrupt resumes from it.
        catalogue: a packing catalogue loaded if present and saved after.
        bins, exclude_rattlers: the basin profiles' bins and distance.
    """
    k = nudges + 1
    return CensusReport(
        _run(
            progress,
            samples * k,
            "census",
            lambda tick: _basins.census(
                n,
                sizes,
                samples,
                seed=seed,
                protocol=protocol,
                preset=preset,
                nudges=nudges,
                records=_path(records),
                batch=batch,
                catalogue=_path(catalogue),
                bins=bins,
                exclude_rattlers=exclude_rattlers,
                backend=backend,
                precision=precision,
                threads=threads,
                cpu_lanes=cpu_lanes,
                progress=tick,
                **fields,
            ),
        )
    )


# ---------------------------------------------------------------- the finder


@dataclass(frozen=True)
class Runs:
    """The packing finder's results on M starts, named as the map CSV's
    columns (:data:`MAP_COLUMN_TABLE`, scope ``run``): ``status``,
    ``phi_j``, ``v_per_n``, ``comp_steps`` (also ``compression_steps``),
    ``md_steps`` (M,), and ``final_positions`` (M, N, 2); with
    ``classify=True`` also the classification columns (scope ``class``:
    ``packing``, ``polarization``, ``permutation``, ``microstate``, -1
    where not MS, and ``n_rattlers``), ``unstable`` and the ``catalogue``."""

    final_positions: np.ndarray
    status: np.ndarray
    phi_j: np.ndarray
    v_per_n: np.ndarray
    comp_steps: np.ndarray
    md_steps: np.ndarray
    engine: str
    microstate: Optional[np.ndarray] = None
    packing: Optional[np.ndarray] = None
    polarization: Optional[np.ndarray] = None
    permutation: Optional[np.ndarray] = None
    n_rattlers: Optional[np.ndarray] = None
    unstable: Optional[np.ndarray] = None
    catalogue: Optional[Dict[str, Any]] = field(default=None, repr=False)

    @property
    def jammed(self) -> np.ndarray:
        return self.status == "jammed"

    @property
    def compression_steps(self) -> np.ndarray:
        """The CSV's ``comp_steps``, by its longer name."""
        return self.comp_steps


def run(
    starts: Any,
    protocol: Optional[Protocol] = None,
    *,
    sizes: str = "mono",
    classify: bool = False,
    backend: str = _D["run"]["backend"],
    precision: str = _D["run"]["precision"],
    threads: Optional[int] = None,
    cpu_lanes: str = _D["run"]["cpu_lanes"],
    progress: Progress = None,
) -> Runs:
    """Run the packing finder from arbitrary starts.

    Args:
        starts: positions of shape (M, N, 2) in the unit box, by label
            (small disks first with ``sizes="bi"``).
        protocol: a :class:`Protocol` (default: ``standard``, the default protocol).
        sizes: ``"mono"`` or ``"bi"``.
        classify: also number the final packings in a fresh catalogue.
    """
    a = np.asarray(starts)
    if a.dtype == object or not (np.issubdtype(a.dtype, np.number) or a.dtype == bool):
        raise TypeError(f"starts must be an array of numbers, got dtype {a.dtype}")
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.ndim != 3 or a.shape[2] != 2:
        raise ValueError(f"starts must have shape (M, N, 2), got {a.shape}")
    if a.shape[0] == 0:
        raise ValueError("starts holds no start (M = 0)")
    protocol = Protocol() if protocol is None else protocol
    if not isinstance(protocol, Protocol):
        raise TypeError("protocol must be a basins.Protocol")
    d = _run(
        progress,
        a.shape[0],
        "runs",
        lambda tick: _basins.run(
            a,
            sizes,
            protocol,
            classify=classify,
            backend=backend,
            precision=precision,
            threads=threads,
            cpu_lanes=cpu_lanes,
            progress=tick,
        ),
    )
    d["status"] = np.array(d["status"], dtype=str)
    if "catalogue" in d:
        d["catalogue"] = json.loads(d["catalogue"])
    return Runs(**d)
