"""Type stubs of the native module `basins._basins` (python/src/*.rs).

Defaults written `...` are the library's (`_defaults()` has their values).

`Scene`, `Protocol` and `GpuError` are public as `basins.Scene`,
`basins.Protocol` and `basins.GpuError`; the rest is used by
`basins/__init__.py`, whose functions are the public API.
"""

from os import PathLike
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

_Path = Union[str, PathLike[str]]
_Tick = Optional[Callable[[int], Any]]

VERSION: str

class GpuError(RuntimeError):
    """The GPU engine cannot run: no adapter, a missing feature or a lost device."""

class Protocol:
    """The packing-finder protocol (docs/model.md): the default protocol
    (`standard`), or a named preset (`Protocol("reference")`, the contract;
    the others in docs/model.md, "Presets"), with any field overridden by
    keyword. A preset keeps `b_tilde` (the damping is the physics under
    study, not an accuracy knob). The fields are the rows of
    `Protocol.fields()`; a value the finder cannot run with raises
    `ValueError` naming the field, an unknown keyword `TypeError`."""

    def __init__(
        self,
        preset: Optional[str] = None,
        *,
        # <protocol-keywords> generated from the protocol's table: BASINS_BLESS=1 cargo test --test fields
        b_tilde: Optional[float] = None,
        dt_tilde: Optional[float] = None,
        dphi: Optional[float] = None,
        k_tol: Optional[float] = None,
        v_tol: Optional[float] = None,
        max_relax_steps: Optional[int] = None,
        escape: Optional[float] = None,
        confirm_k_tol: Optional[float] = None,
        saddle_retries: Optional[int] = None,
        damping_scaled_k_tol: Optional[bool] = None,
        saddle_descent: Optional[bool] = None,
        fire_resolution: Optional[bool] = None,
        settle: Optional[bool] = None,
        # </protocol-keywords>
    ) -> None: ...
    # <protocol-properties> generated from the protocol's table: BASINS_BLESS=1 cargo test --test fields
    @property
    def b_tilde(self) -> float:
        """Damping b_tilde = b sigma_s: 0.01 inertial ... 10 overdamped; the physics under study, kept when a preset is named [positive; standard 1, reference 1; effect: dynamics]"""
    @property
    def dt_tilde(self) -> float:
        """MD time step in units of the small diameter [positive, at most 0.5; standard 0.2, reference 0.05; effect: dynamics]"""
    @property
    def dphi(self) -> float:
        """First compression step in packing fraction, halved at every reversal of the bisection [positive, at most 0.1; standard 0.001, reference 1e-4; effect: compression]"""
    @property
    def k_tol(self) -> float:
        """Kinetic energy per disk K/N that ends a relaxation [positive; standard 1e-20, reference 1e-25; effect: stopping]"""
    @property
    def v_tol(self) -> float:
        """Jamming window V_tol <= V/N <= 2 V_tol that ends the compression [positive; standard 1e-16, reference 1e-16; effect: compression]"""
    @property
    def max_relax_steps(self) -> int:
        """MD steps after which a relaxation fails (relax-failed) [an integer from 1; standard 1e9, reference 1e9; effect: stopping]"""
    @property
    def escape(self) -> float:
        """Seeded kick at the start of every relaxation with contacts, in units of sigma_s [0 (off) or positive, at most 1e-6; standard 0, reference 0; effect: kick]"""
    @property
    def confirm_k_tol(self) -> float:
        """K/N of the jam confirmation: one more relaxation before a state counts as jammed [0 (off) or positive; standard 1e-25, reference 0; effect: confirmation]"""
    @property
    def saddle_retries(self) -> int:
        """Rounds of saddle resolution: a jammed state that is not MS is displaced or descended and compressed again [0 to 16; standard 8, reference 0; effect: retry]"""
    @property
    def damping_scaled_k_tol(self) -> bool:
        """Scale k_tol and confirm_k_tol with the damping: b_tilde^-4 above 1, (b_tilde / 0.1)^2 below 0.1 [true or false; standard true, reference false; effect: stopping]"""
    @property
    def saddle_descent(self) -> bool:
        """Check jammed states by their dynamical matrix and relax saddles down their unstable modes at their own curvature's damping [true or false; standard true, reference false; effect: descent]"""
    @property
    def fire_resolution(self) -> bool:
        """Finish the resolution's relaxations still running after 1e5 damped MD steps by FIRE, at the same residual force [true or false; standard true, reference false; effect: fire]"""
    @property
    def settle(self) -> bool:
        """Settle every jammed state: check it again after each relaxation, confirm only a creeping one, step a floppy one along its soft modes [true or false; standard true, reference false; effect: soft-modes]"""
    # </protocol-properties>
    @staticmethod
    def fields() -> List[Dict[str, Any]]:
        """The protocol's table: one dict per field (`name`, `kind`, `range`,
        `standard`, `reference`, `effect`, `help`)."""
    @property
    def preset(self) -> Optional[str]:
        """The preset whose accuracy knobs these are (`None`: custom)."""
    def describe(self) -> str:
        """One line: the preset (or "custom") and every value."""
    def __eq__(self, other: object) -> bool: ...

class Scene:
    """A basin slice: the system, the protocol, the fixed partners, the free
    disk's grid and how the map is shown, as a `.toml` scene file holds it.

    `Scene(base=None, **changes)` is `base` (default: the paper's Fig. 2
    slice) with the changes, checked; a new `n` or `sizes` needs new
    `partners` (every label but the free one, in label order). A bad value
    raises `ValueError` with the library's message (field and reason)."""

    def __init__(
        self,
        base: Optional[Scene] = None,
        *,
        n: Optional[int] = None,
        sizes: Optional[str] = None,
        free: Optional[int] = None,
        partners: Optional[Sequence[Tuple[float, float]]] = None,
        window: Optional[Tuple[float, float, float, float]] = None,
        width: Optional[int] = None,
        height: Optional[int] = None,
        nudges: Optional[int] = None,
        protocol: Optional[Protocol] = None,
        preset: Optional[str] = None,
        color: Optional[str] = None,
        mark_rattlers: Optional[bool] = None,
        show_filled: Optional[bool] = None,
        # <protocol-keywords> generated from the protocol's table: BASINS_BLESS=1 cargo test --test fields
        b_tilde: Optional[float] = None,
        dt_tilde: Optional[float] = None,
        dphi: Optional[float] = None,
        k_tol: Optional[float] = None,
        v_tol: Optional[float] = None,
        max_relax_steps: Optional[int] = None,
        escape: Optional[float] = None,
        confirm_k_tol: Optional[float] = None,
        saddle_retries: Optional[int] = None,
        damping_scaled_k_tol: Optional[bool] = None,
        saddle_descent: Optional[bool] = None,
        fire_resolution: Optional[bool] = None,
        settle: Optional[bool] = None,
        # </protocol-keywords>
    ) -> None: ...
    @staticmethod
    def load(path: _Path) -> Scene:
        """Read and check a scene file (TOML), as `basins map SCENE` does."""
    @staticmethod
    def from_toml(text: str, name: str = "<text>") -> Scene:
        """Parse scene text; `name` names the source in error messages."""
    def to_toml(self) -> str:
        """The scene as TOML, exactly what `Scene.from_toml` reads back."""
    def save(self, path: _Path) -> None: ...
    @property
    def title(self) -> str: ...
    @property
    def n(self) -> int: ...
    @property
    def sizes(self) -> str:
        """`"mono"` or `"bi"` (floor(N/2) large disks of ratio 1.4, labelled last)."""
    @property
    def diameters(self) -> List[float]:
        """Each label's diameter relative to a small disk's."""
    @property
    def free(self) -> int: ...
    @property
    def partners(self) -> List[Tuple[float, float]]: ...
    @property
    def window(self) -> Tuple[float, float, float, float]:
        """`(x0, x1, y0, y1)`: the part of the box the grid spans."""
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def nudges(self) -> int: ...
    @property
    def protocol(self) -> Protocol: ...
    @property
    def color(self) -> str: ...
    @property
    def mark_rattlers(self) -> bool: ...
    @property
    def show_filled(self) -> bool: ...
    @property
    def starts(self) -> np.ndarray:
        """The free disk's start at every pixel, shape (height, width, 2), row 0 at the top."""
    def __eq__(self, other: object) -> bool: ...

class Map:
    scene: Scene
    engine: str
    elapsed_s: float
    precision: str
    def arrays(self) -> Dict[str, Any]: ...
    def csv(self) -> str: ...
    def write_csv(self, path: str) -> None: ...
    def write_png(self, path: str, scale: Optional[int] = None) -> None: ...
    def summary_json(self) -> str: ...
    def catalogue_json(self) -> str: ...
    def save_catalogue(self, path: str) -> None: ...
    def measures_json(self, box_side: int = ...) -> str: ...

class Census:
    def json(self) -> str: ...
    def save_json(self, path: str) -> None: ...
    def text(self) -> str: ...

class Diff:
    def json(self) -> str: ...
    def save_json(self, path: str) -> None: ...
    def text(self) -> str: ...
    def classes(self) -> List[str]: ...
    def write_png(self, path: str, scale: Optional[int] = None) -> None: ...

def map(
    scene: Scene,
    *,
    nudges: Optional[int] = None,
    refine: str = ...,
    backend: str = ...,
    precision: str = ...,
    threads: Optional[int] = None,
    cpu_lanes: str = ...,
    catalogue: Optional[str] = None,
    records: Optional[str] = None,
    batch: int = ...,
    progress: _Tick = None,
) -> Map: ...
def census(
    n: int,
    sizes: str,
    samples: int,
    *,
    seed: int = ...,
    protocol: Optional[Protocol] = None,
    preset: Optional[str] = None,
    nudges: int = 0,
    records: Optional[str] = None,
    batch: int = ...,
    catalogue: Optional[str] = None,
    bins: int = ...,
    exclude_rattlers: bool = ...,
    backend: str = ...,
    precision: str = ...,
    threads: Optional[int] = None,
    cpu_lanes: str = ...,
    progress: _Tick = None,
    # <protocol-keywords> generated from the protocol's table: BASINS_BLESS=1 cargo test --test fields
    b_tilde: Optional[float] = None,
    dt_tilde: Optional[float] = None,
    dphi: Optional[float] = None,
    k_tol: Optional[float] = None,
    v_tol: Optional[float] = None,
    max_relax_steps: Optional[int] = None,
    escape: Optional[float] = None,
    confirm_k_tol: Optional[float] = None,
    saddle_retries: Optional[int] = None,
    damping_scaled_k_tol: Optional[bool] = None,
    saddle_descent: Optional[bool] = None,
    fire_resolution: Optional[bool] = None,
    settle: Optional[bool] = None,
    # </protocol-keywords>
) -> Census: ...
def diff(a: Union[Map, str], b: Union[Map, str]) -> Diff: ...
class Continuation:
    field: str
    values: List[float]
    def maps(self) -> List[Map]: ...
    def fractions(self) -> Dict[str, Any]: ...
    def fractions_csv(self) -> str: ...
    def tipping(self, a: Optional[int] = None, b: Optional[int] = None) -> List[Dict[str, Any]]: ...
    def catalogue_json(self) -> str: ...
    def write_movie(self, path: str, frame_ms: int = 1200, scale: Optional[int] = None) -> None: ...
def continuation(
    scene: Scene,
    field: str,
    values: List[float],
    *,
    nudges: Optional[int] = None,
    refine: str = ...,
    backend: str = ...,
    precision: str = ...,
    threads: Optional[int] = None,
    cpu_lanes: str = ...,
    records: Optional[str] = None,
    batch: int = ...,
    progress: _Tick = None,
) -> Continuation: ...
def uncertainty(
    scene: Scene,
    *,
    eps: Optional[List[float]] = None,
    directions: int = ...,
    box_side: int = ...,
    backend: str = ...,
    precision: str = ...,
    threads: Optional[int] = None,
    cpu_lanes: str = ...,
    progress: _Tick = None,
) -> str: ...
def run(
    starts: np.ndarray,
    sizes: str,
    protocol: Protocol,
    *,
    classify: bool = False,
    backend: str = ...,
    precision: str = ...,
    threads: Optional[int] = None,
    cpu_lanes: str = ...,
    progress: _Tick = None,
) -> Dict[str, Any]: ...
def _map_from_state(state: bytes) -> Map: ...
def _census_from_state(state: bytes) -> Census: ...
def _choices(kind: str) -> List[str]: ...
def _protocol_fields() -> List[Dict[str, Any]]: ...
def _map_columns() -> List[Dict[str, str]]: ...
def _final_positions() -> Tuple[str, str, str]: ...
def _defaults() -> Dict[str, Dict[str, Any]]: ...
def _default_eps(scene: Scene) -> List[float]: ...
