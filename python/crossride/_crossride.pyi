"""Stubs of the native module (crates/crossride-py/src/lib.rs).

The public API is crossride/__init__.py, which is fully annotated; these
stubs describe what it calls. Errors are raised as the classes of
crossride.errors (CaptureError, CatalogError, InputError, CrossrideError).
"""

from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str
PASS_COLUMNS: List[str]

class NativeCapture:
    @property
    def source(self) -> str: ...
    @property
    def format(self) -> str: ...
    @property
    def rate_hz(self) -> float: ...
    @property
    def samples(self) -> int: ...
    @property
    def truncated(self) -> bool: ...
    def t_s(self) -> npt.NDArray[np.float64]: ...
    def channel(self, name: str) -> Optional[npt.NDArray[np.float64]]: ...
    def block_starts(self) -> List[int]: ...
    def metadata_json(self) -> str: ...
    def damage_json(self) -> str: ...
    def info_json(self) -> str: ...
    def fixes_json(self) -> str: ...

def read_capture(
    path: str,
    *,
    gps: Optional[str] = None,
    columns: Optional[str] = None,
    device_at: str = "floor",
    imu_topic: Optional[str] = None,
    fix_topic: Optional[str] = None,
) -> NativeCapture: ...
def passes(
    captures: List[NativeCapture], catalog: str, *, max_hdop: float = 5.0
) -> Tuple[List[Tuple[str, str, Any, Optional[List[str]]]], str, List[str]]: ...
def calibrate(
    captures: List[NativeCapture],
    catalog: str,
    *,
    free: str = "Kse,cse,K1,c1,K2,M2",
    quarter_body_kg: Optional[float] = None,
    curb_weight_kg: Optional[float] = None,
    runs: int = 40,
    bootstrap: int = 200,
    seed: int = 2021,
    model: Optional[str] = None,
) -> Tuple[str, List[str]]: ...
def diagnose(
    captures: List[NativeCapture],
    catalog: str,
    *,
    calibration: Optional[str] = None,
    seed: int = 2021,
) -> Tuple[str, List[str]]: ...
def survey(
    captures: List[str],
    catalog: str,
    *,
    calibration: Optional[str] = None,
    runs: int = 200,
    seed: int = 2021,
    model: Optional[str] = None,
    gps: Optional[str] = None,
    columns: Optional[str] = None,
    device_at: str = "floor",
    imu_topic: Optional[str] = None,
    fix_topic: Optional[str] = None,
) -> str: ...
def extract(
    capture: str,
    catalog: str,
    *,
    gps: Optional[str] = None,
    columns: Optional[str] = None,
    device_at: str = "floor",
    imu_topic: Optional[str] = None,
    fix_topic: Optional[str] = None,
) -> Tuple[bytes, Optional[str]]: ...
def survey_from_extracts(
    extracts: List[Union[str, bytes]],
    catalog: str,
    *,
    calibration: Optional[str] = None,
    runs: int = 200,
    seed: int = 2021,
    model: Optional[str] = None,
) -> str: ...
def evaluate(
    signal: npt.NDArray[np.float64],
    rate_hz: float,
    *,
    weighting: str = "Wk",
    method: str = "iir",
    from_s: Optional[float] = None,
    to_s: Optional[float] = None,
) -> str: ...
def weigh(
    signal: npt.NDArray[np.float64],
    rate_hz: float,
    *,
    weighting: str = "Wk",
    method: str = "iir",
) -> npt.NDArray[np.float64]: ...
def comfort_class(a_w_mps2: float) -> Optional[str]: ...
def iso_reactions(a_w_mps2: float) -> List[str]: ...
