"""OpenCV contrib trackers (KCF, CSRT, MIL) behind the :class:`~perception.trackers.base.Tracker` protocol.

Config keys are the fields of the matching ``cv2.Tracker*.Params`` (same names, same defaults), plus
``train_on_init`` for KCF. What the wrappers add to OpenCV:

* frames are checked (uint8, HxW or HxWx3, same size as at ``init``) and grey is given as BGR, since a
  one-channel frame crashes KCF with its default colour-names features;
* the box is turned into whole pixels clipped into the frame (OpenCV wants an integer box);
* KCF's ``init`` learns nothing (its first ``update`` trains on whatever frame it gets), so the wrapper
  calls ``update(init_frame)`` right after ``init``: mean IoU against truth on a simulated crossing
  robot goes from 0.86 to 0.93, on a walking person from 0.65 to 0.73 (``tests/test_trackers.py``);
* ``update`` returns ``(False, None)`` when OpenCV reports failure or the box's centre left the frame,
  otherwise the box clipped to the frame;
* ``reinit(frame, box)`` re-creates the OpenCV tracker: KCF never changes the box size, so the caller
  corrects it this way from a detection or from depth.

OpenCV gives no confidence (``getTrackingScore`` is -1 for all three), which is why
:mod:`perception.verification` checks the track. Cost per update at 640x480 on a 2-core machine busy
with other work (median): KCF 17 ms for a 70x82 box, 26 ms for 59x268; CSRT 56-65 ms; MIL 62-68 ms.
Unloaded, the API notes measured KCF 2.4 ms, CSRT 30 ms, MIL 59 ms for 80x120. KCF's cost grows with
the box up to ``max_patch_size`` (the patch is shrunk beyond it).
"""

from __future__ import annotations

import time
from typing import Any, ClassVar

import cv2
import numpy as np

from perception.frames import Box
from perception.trackers.base import TrackerError, check_box, check_frame, clip_to_frame

_KCF_FEATURES = {"gray": 1, "cn": 2}  # cv2.TrackerKCF_GRAY, cv2.TrackerKCF_CN (CUSTOM needs a C++ callback)


def _kcf_mode(key: str, value: Any) -> int:
    """A KCF feature set: "gray", "cn", "gray+cn" (or "" for none), or the OpenCV bit flags 0..3."""
    if isinstance(value, str):
        parts = [p.strip().lower() for p in value.split("+") if p.strip()]
        bad = [p for p in parts if p not in _KCF_FEATURES]
        if bad:
            raise TrackerError(f"kcf: {key} has unknown feature(s) {bad}; use 'gray', 'cn' or 'gray+cn'")
        return sum({_KCF_FEATURES[p] for p in parts})
    if isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= 3:
        return value
    raise TrackerError(f"kcf: {key} must be 'gray', 'cn', 'gray+cn', '' or a flag 0..3, got {value!r}")


class OpenCvTracker:
    """Shared wrapper; a subclass names its ``cv2.Tracker*`` class and may check its config."""

    name: ClassVar[str] = ""
    _cv_class: ClassVar[Any] = None
    _extra_options: ClassVar[dict[str, Any]] = {}  # keys of the wrapper, not of cv2 Params
    _default_overrides: ClassVar[dict[str, Any]] = {}  # cv2 Params defaults this wrapper changes

    def __init__(self, **config: Any) -> None:
        options = self.options()
        unknown = sorted(set(config) - set(options))
        if unknown:
            raise TrackerError(f"{self.name}: unknown config key(s) {', '.join(unknown)}; "
                               f"accepted: {', '.join(sorted(options))}")
        self.config: dict[str, Any] = {**options, **{k: self._convert(k, v, options[k]) for k, v in config.items()}}
        self._check_config(self.config)
        self._params = self._cv_class.Params()
        for key in options:
            if key not in self._extra_options:
                setattr(self._params, key, self.config[key])
        self._cv: Any = None
        self._shape: tuple[int, ...] | None = None
        self.box: Box | None = None  # last box returned (or given to init), None once lost
        self.last_update_ms = 0.0  # time the last OpenCV update took

    @classmethod
    def options(cls) -> dict[str, Any]:
        """Accepted config keys with their defaults."""
        p = cls._cv_class.Params()
        params = {a: getattr(p, a) for a in dir(p) if not a.startswith("_")}
        return {**params, **cls._default_overrides, **cls._extra_options}

    def _convert(self, key: str, value: Any, default: Any) -> Any:
        if isinstance(default, bool):
            ok = isinstance(value, bool | np.bool_)
            value = bool(value)
        elif isinstance(default, int):
            ok = isinstance(value, int | np.integer) and not isinstance(value, bool)
            value = int(value) if ok else value
        elif isinstance(default, float):
            ok = isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)
            value = float(value) if ok else value
        else:
            ok = isinstance(value, type(default))
        if not ok:
            raise TrackerError(f"{self.name}: config key {key} must be {type(default).__name__}, got {value!r}")
        return value

    def _check_config(self, config: dict[str, Any]) -> None:
        """Range checks for a subclass; raise TrackerError naming the key."""

    def _positive(self, config: dict[str, Any], *keys: str) -> None:
        for k in keys:
            if not config[k] > 0:
                raise TrackerError(f"{self.name}: {k} must be > 0, got {config[k]!r}")

    def _unit(self, config: dict[str, Any], *keys: str) -> None:
        for k in keys:
            if not 0.0 <= config[k] <= 1.0:
                raise TrackerError(f"{self.name}: {k} must be in [0, 1], got {config[k]!r}")

    # -- the Tracker protocol ----------------------------------------------------------------------------------
    def init(self, frame: np.ndarray, box: Box) -> None:
        bgr = check_frame(frame, self.name)
        ibox = check_box(box, bgr.shape, self.name)
        self._cv = self._cv_class.create(self._params)
        self._cv.init(bgr, ibox)
        self._after_init(bgr)
        self._shape = bgr.shape
        self.box = tuple(float(v) for v in ibox)  # type: ignore[assignment]

    def reinit(self, frame: np.ndarray, box: Box) -> None:
        """Start again from ``box`` (a new OpenCV tracker: a new size for KCF, a fresh model for all)."""
        self.init(frame, box)

    def update(self, frame: np.ndarray) -> tuple[bool, Box | None]:
        if self._cv is None:
            raise TrackerError(f"{self.name}: update() before init(frame, box)")
        bgr = check_frame(frame, self.name)
        if bgr.shape != self._shape:
            raise TrackerError(f"{self.name}: frame is {bgr.shape[1]}x{bgr.shape[0]} but the tracker was "
                               f"initialised on {self._shape[1]}x{self._shape[0]}; reinit() for a new size")
        t0 = time.perf_counter()
        try:
            ok, raw = self._cv.update(bgr)
        except cv2.error:  # OpenCV refuses a degenerate state (e.g. a box squeezed at the border): lost
            ok, raw = False, None
        self.last_update_ms = (time.perf_counter() - t0) * 1e3
        box = clip_to_frame(raw, bgr.shape) if ok else None
        self.box = box
        return (box is not None), box

    def _after_init(self, bgr: np.ndarray) -> None:
        """Hook run right after the OpenCV ``init`` on the same frame."""

    def __repr__(self) -> str:
        changed = {k: v for k, v in self.config.items() if v != self.options()[k]}
        return f"{type(self).__name__}({', '.join(f'{k}={v!r}' for k, v in changed.items())})"


class KcfTracker(OpenCvTracker):
    """Kernelized correlation filter (Henriques et al. 2015), the Luo paper's tracker: fast, fixed box size.

    Reports failure only when its response peak falls under ``detect_thresh``; this wrapper's default
    is 0.4 instead of OpenCV's 0.5, which lost a fully visible robot passing a high-contrast obstacle in
    the simulator (0.4 kept it, and still reports the loss when a person walks in front of the target).
    ``train_on_init`` (default True) trains on the init frame; turn it off only to measure what it buys.
    """

    name = "kcf"
    _cv_class = cv2.TrackerKCF
    _extra_options: ClassVar[dict[str, Any]] = {"train_on_init": True}
    _default_overrides: ClassVar[dict[str, Any]] = {"detect_thresh": 0.4}

    def _convert(self, key: str, value: Any, default: Any) -> Any:
        if key in ("desc_pca", "desc_npca"):
            return _kcf_mode(key, value)
        return super()._convert(key, value, default)

    def _check_config(self, config: dict[str, Any]) -> None:
        self._unit(config, "detect_thresh", "interp_factor", "pca_learning_rate")
        self._positive(config, "sigma", "lambda_", "output_sigma_factor", "max_patch_size", "compressed_size")
        if config["desc_pca"] == 0 and config["desc_npca"] == 0:
            raise TrackerError("kcf: desc_pca and desc_npca are both empty; KCF needs at least one feature set")

    def _after_init(self, bgr: np.ndarray) -> None:
        if self.config["train_on_init"]:
            self._cv.update(bgr)  # the first update trains the filter; give it the frame the box belongs to


class CsrtTracker(OpenCvTracker):
    """Discriminative correlation filter with channel and spatial reliability: slower, adapts the box size."""

    name = "csrt"
    _cv_class = cv2.TrackerCSRT

    def _check_config(self, config: dict[str, Any]) -> None:
        self._unit(config, "filter_lr", "weights_lr", "histogram_lr", "scale_lr")
        self._positive(config, "padding", "template_size", "number_of_scales", "scale_step", "admm_iterations",
                       "histogram_bins")
        if config["window_function"] not in ("hann", "cheb", "kaiser"):
            raise TrackerError(f"csrt: window_function must be 'hann', 'cheb' or 'kaiser', "
                               f"got {config['window_function']!r}")


class MilTracker(OpenCvTracker):
    """Multiple-instance learning tracker: robust to partial occlusion, slow, never reports failure."""

    name = "mil"
    _cv_class = cv2.TrackerMIL

    def _check_config(self, config: dict[str, Any]) -> None:
        self._positive(config, "featureSetNumFeatures", "samplerInitInRadius", "samplerSearchWinSize",
                       "samplerTrackInRadius", "samplerInitMaxNegNum", "samplerTrackMaxNegNum",
                       "samplerTrackMaxPosNum")
