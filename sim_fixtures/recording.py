"""Versioned on-disk fixture streams: record the simulator's per-tick FrameBundles, replay them bit for bit.

Layout of a recording directory::

    manifest.json            format, version, created_by, scenario_raw, dt_s, robots, cameras, rgb_format,
                             jpeg_quality, n_ticks, complete (false until Recorder.close())
    frames.jsonl             one JSON line per tick, appended after that tick's files are on disk:
                             {"tick": n, "robots": {name: {
                                 "meta": bundle.meta(),
                                 "files": {camera: {"path", "crc32", "bytes", "shape", "dtype"}},
                                 "depth": {...same keys...} | null}}}
    frames/{tick:06d}/{robot}_{camera}.png   RGB (PNG, or .jpg when rgb_format="jpeg"), thermal (always PNG)
    frames/{tick:06d}/{robot}_depth.png      depth as 16-bit PNG of whole millimetres, 0 = invalid (NaN)
    frames/{tick:06d}/{robot}_scan_{laser}.png   a laser sweep as a 1xN 16-bit PNG of whole millimetres, 0 = no return

A robot entry whose bundle carries laser sweeps (``FrameBundle.scans``) also has
``"scans": {laser: {"t", "info": LaserInfo fields, "file": {...same keys as files...}}}``; entries without
it (and recordings made before scans existed) replay with no scans.

``tick`` in frames.jsonl (and in the folder names) is the 0-based sequence number of the written tick;
each robot's own simulator tick is in its ``meta``. A crash leaves a readable prefix: files are written
first, then the index line is appended and flushed, and ``manifest.json`` says ``complete: false``.

On replay every file's size and CRC32 is checked before decoding; a broken tick (truncated or
unparsable index line, missing file, wrong size, CRC mismatch, undecodable image) raises (strict)
or is recorded in :attr:`ReplaySource.errors` (non-strict), in both cases after every good tick
before it has been yielded.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import zlib
from collections.abc import Iterator, Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

import cv2
import numpy as np

from perception.frames import (
    CameraInfo,
    FrameBundle,
    LaserScan,
    camera_info_from_dict,
    camera_info_to_dict,
    depth_from_mm_u16,
    depth_to_mm_u16,
    laser_info_from_dict,
    laser_info_to_dict,
)

FORMAT = "target-tracker-fixture"
VERSION = 1
CREATED_BY = "target-tracker sim_fixtures.recording"
MANIFEST = "manifest.json"
INDEX = "frames.jsonl"
FRAMES_DIR = "frames"
DEPTH_NAME = "depth"
RGB_FORMATS = {"png": "png", "jpeg": "jpeg", "jpg": "jpeg"}
PNG_COMPRESSION = 1

_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_PNG_PARAMS = [cv2.IMWRITE_PNG_COMPRESSION, PNG_COMPRESSION]


class RecordingError(Exception):
    """A recording that cannot be (fully) read.

    ``tick`` is the broken tick (None for problems with the recording as a whole), ``path`` the file
    that is broken, ``robot`` / ``camera`` the stream it belongs to where known.
    """

    def __init__(self, message: str, *, tick: int | None = None, path: Path | str | None = None,
                 robot: str | None = None, camera: str | None = None) -> None:
        super().__init__(message)
        self.tick = tick
        self.path = None if path is None else Path(path)
        self.robot = robot
        self.camera = camera


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):  # numpy scalars (float32, int64, bool_) -> the same value as a Python scalar
        return o.item()
    raise TypeError(f"{type(o).__name__} is not JSON-serialisable")


def _dumps(obj: Any) -> str:
    return json.dumps(obj, default=_json_default, separators=(",", ":"))


def _write_json_atomic(path: Path, obj: Any) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(obj, f, default=_json_default, indent=2)
        f.write("\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _check_name(kind: str, name: str) -> None:
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise ValueError(f"{kind} name {name!r} cannot be used in a file name (letters, digits, '_', '.', '-')")


def _check_image(arr: np.ndarray, what: str) -> None:
    if not isinstance(arr, np.ndarray):
        raise ValueError(f"{what}: expected a numpy array, got {type(arr).__name__}")
    if arr.dtype not in (np.uint8, np.uint16):
        raise ValueError(f"{what}: dtype {arr.dtype} cannot be stored losslessly as PNG (uint8 or uint16 only)")
    if arr.ndim not in (2, 3) or (arr.ndim == 3 and arr.shape[2] not in (1, 3, 4)) or arr.size == 0:
        raise ValueError(f"{what}: shape {arr.shape} is not an HxW or HxWx{{1,3,4}} image")


class Recorder:
    """Write a fixture stream, one :meth:`write` per tick; :meth:`close` (or leaving a ``with``) finishes it.

    ``cameras`` maps robot name -> camera name -> CameraInfo; every bundle written must belong to one of
    these robots and carry only these cameras. Depth must already be quantised to whole millimetres
    (:func:`perception.frames.quantise_depth_m`) so that replay returns exactly what was written.
    An existing recording in ``out_dir`` is refused unless ``overwrite=True``.
    """

    def __init__(self, out_dir: str | os.PathLike[str], scenario_raw: dict[str, Any],
                 cameras: Mapping[str, Mapping[str, CameraInfo]], dt_s: float, rgb_format: str = "png",
                 jpeg_quality: int = 95, *, overwrite: bool = False) -> None:
        fmt = RGB_FORMATS.get(str(rgb_format).lower())
        if fmt is None:
            raise ValueError(f"rgb_format must be 'png' or 'jpeg', not {rgb_format!r}")
        if not (isinstance(jpeg_quality, int) and 0 <= jpeg_quality <= 100):
            raise ValueError(f"jpeg_quality must be an int in 0..100, not {jpeg_quality!r}")
        self.out_dir = Path(out_dir)
        self.rgb_format = fmt
        self.jpeg_quality = jpeg_quality
        self.dt_s = float(dt_s)
        self.cameras: dict[str, dict[str, CameraInfo]] = {r: dict(cams) for r, cams in cameras.items()}
        self.robots = list(self.cameras)
        seen: dict[str, tuple[str, str]] = {}
        for robot, cams in self.cameras.items():
            _check_name("robot", robot)
            for cam, info in cams.items():
                _check_name("camera", cam)
                if cam == DEPTH_NAME:
                    raise ValueError(f"robot {robot!r}: camera name {DEPTH_NAME!r} is reserved for the depth map")
                if not isinstance(info, CameraInfo):
                    raise ValueError(f"robot {robot!r}, camera {cam!r}: expected a CameraInfo, "
                                     f"got {type(info).__name__}")
            for cam in [*cams, DEPTH_NAME]:
                stem = f"{robot}_{cam}"
                if stem in seen and seen[stem] != (robot, cam):
                    raise ValueError(f"robot {robot!r} camera {cam!r} and robot {seen[stem][0]!r} camera "
                                     f"{seen[stem][1]!r} would share the file name {stem}")
                seen[stem] = (robot, cam)
        try:
            self._scenario_raw = json.loads(_dumps(scenario_raw))
        except (TypeError, ValueError) as e:
            raise ValueError(f"scenario_raw is not JSON-serialisable: {e}") from e

        if (self.out_dir / MANIFEST).exists() or (self.out_dir / INDEX).exists():
            if not overwrite:
                raise FileExistsError(f"{self.out_dir} already holds a recording (pass overwrite=True to replace it)")
            for name in (MANIFEST, INDEX):
                (self.out_dir / name).unlink(missing_ok=True)
            shutil.rmtree(self.out_dir / FRAMES_DIR, ignore_errors=True)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        (self.out_dir / FRAMES_DIR).mkdir(exist_ok=True)
        self.n_ticks = 0
        self.closed = False
        self._write_manifest(complete=False, n_ticks=None)
        self._index = open(self.out_dir / INDEX, "w", encoding="utf-8")  # noqa: SIM115 - kept open across ticks

    # -- manifest -----------------------------------------------------------------------------------------
    def _manifest(self, complete: bool, n_ticks: int | None, error: str | None = None) -> dict[str, Any]:
        m: dict[str, Any] = {
            "format": FORMAT, "version": VERSION, "created_by": CREATED_BY,
            "scenario_raw": self._scenario_raw, "dt_s": self.dt_s, "robots": list(self.robots),
            "cameras": {r: {c: camera_info_to_dict(i) for c, i in cams.items()} for r, cams in self.cameras.items()},
            "rgb_format": self.rgb_format, "jpeg_quality": self.jpeg_quality,
            "n_ticks": n_ticks, "complete": complete,
        }
        if error is not None:
            m["error"] = error
        return m

    def _write_manifest(self, complete: bool, n_ticks: int | None, error: str | None = None) -> None:
        _write_json_atomic(self.out_dir / MANIFEST, self._manifest(complete, n_ticks, error))

    # -- ticks --------------------------------------------------------------------------------------------
    def _encode(self, arr: np.ndarray, jpeg: bool) -> tuple[bytes, str]:
        if jpeg:
            ok, buf = cv2.imencode(".jpg", arr, [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
            ext = "jpg"
        else:
            ok, buf = cv2.imencode(".png", arr, _PNG_PARAMS)
            ext = "png"
        if not ok:
            raise ValueError(f"cv2 could not encode an image of shape {arr.shape} dtype {arr.dtype} as {ext}")
        return buf.tobytes(), ext

    def _store(self, tick_dir: Path, rel_dir: str, stem: str, arr: np.ndarray, jpeg: bool) -> dict[str, Any]:
        data, ext = self._encode(arr, jpeg)
        name = f"{stem}.{ext}"
        with open(tick_dir / name, "wb") as f:
            f.write(data)
        return {"path": f"{rel_dir}/{name}", "crc32": zlib.crc32(data), "bytes": len(data),
                "shape": list(arr.shape), "dtype": str(arr.dtype)}

    def write(self, bundles: Mapping[str, FrameBundle]) -> None:
        """Record one tick: ``{robot_name: FrameBundle}`` (a subset of the robots given at construction)."""
        if self.closed:
            raise ValueError(f"recording {self.out_dir} is closed")
        n = self.n_ticks
        where = f"recording {self.out_dir}: tick {n}"
        depth_mm: dict[str, np.ndarray] = {}
        for robot, b in bundles.items():
            if robot not in self.cameras:
                raise ValueError(f"{where}: robot {robot!r} is not in the manifest (robots: {self.robots})")
            if b.robot != robot:
                raise ValueError(f"{where}: bundle under key {robot!r} says robot {b.robot!r}")
            for cam, img in b.images.items():
                if cam not in self.cameras[robot]:
                    raise ValueError(f"{where} (robot {robot!r}): camera {cam!r} is not in the manifest "
                                     f"(cameras: {list(self.cameras[robot])})")
                _check_image(img, f"{where} (robot {robot!r}, camera {cam!r})")
            if b.depth is not None:
                d = np.asarray(b.depth)
                if d.ndim != 2 or d.size == 0 or d.dtype.kind != "f":
                    raise ValueError(f"{where} (robot {robot!r}): depth must be a float HxW array, "
                                     f"got {d.dtype} {d.shape}")
                mm = depth_to_mm_u16(d)
                if not np.array_equal(depth_from_mm_u16(mm), d, equal_nan=True):
                    raise ValueError(f"{where} (robot {robot!r}): depth is not quantised to whole millimetres "
                                     "(pass it through perception.frames.quantise_depth_m)")
                depth_mm[robot] = mm
            for name, scan in b.scans.items():
                _check_name("laser", name)
                r = np.asarray(getattr(scan, "ranges", None))
                if not isinstance(scan, LaserScan) or r.ndim != 1 or r.dtype.kind != "f" \
                        or r.size != scan.info.n_beams:
                    raise ValueError(f"{where} (robot {robot!r}): scan {name!r} must be a LaserScan with one float "
                                     "range per beam")
                if not np.array_equal(depth_from_mm_u16(depth_to_mm_u16(r)), r, equal_nan=True):
                    raise ValueError(f"{where} (robot {robot!r}): scan {name!r} ranges are not whole millimetres")
        metas: dict[str, str] = {}
        for robot, b in bundles.items():
            try:
                metas[robot] = _dumps(b.meta())
            except (TypeError, ValueError) as e:
                raise ValueError(f"{where} (robot {robot!r}): meta is not JSON-serialisable: {e}") from e

        rel_dir = f"{FRAMES_DIR}/{n:06d}"
        tick_dir = self.out_dir / rel_dir
        tick_dir.mkdir(exist_ok=True)
        robots_json: list[str] = []
        for robot, b in bundles.items():
            files: dict[str, Any] = {}
            for cam, img in b.images.items():
                info = self.cameras[robot][cam]
                jpeg = (self.rgb_format == "jpeg" and info.modality == "rgb" and img.dtype == np.uint8
                        and img.ndim == 3 and img.shape[2] == 3)
                files[cam] = self._store(tick_dir, rel_dir, f"{robot}_{cam}", img, jpeg)
            depth = None
            if robot in depth_mm:
                depth = self._store(tick_dir, rel_dir, f"{robot}_{DEPTH_NAME}", depth_mm[robot], False)
            scans = {name: {"t": scan.t, "info": laser_info_to_dict(scan.info),
                            "file": self._store(tick_dir, rel_dir, f"{robot}_scan_{name}",
                                                depth_to_mm_u16(np.asarray(scan.ranges))[None, :], False)}
                     for name, scan in b.scans.items()}
            extra = f',"scans":{_dumps(scans)}' if scans else ""
            robots_json.append(f'{json.dumps(robot)}:{{"meta":{metas[robot]},"files":{_dumps(files)},'
                               f'"depth":{_dumps(depth)}{extra}}}')
        # the meta is spliced in as already-serialised text so it is encoded exactly once
        self._index.write(f'{{"tick":{n},"robots":{{{",".join(robots_json)}}}}}\n')
        self._index.flush()
        self.n_ticks = n + 1

    def close(self) -> None:
        """Finish the recording: ``manifest.json`` gets ``n_ticks`` and ``complete: true``. Idempotent."""
        self._finish(complete=True)

    def _finish(self, complete: bool, error: str | None = None) -> None:
        if self.closed:
            return
        self.closed = True
        self._index.flush()
        os.fsync(self._index.fileno())
        self._index.close()
        self._write_manifest(complete=complete, n_ticks=self.n_ticks, error=error)

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is None:
            self.close()
        else:  # the run died: keep what was written, but do not claim the recording is complete
            self._finish(complete=False, error=f"{exc_type.__name__}: {exc}"[:1000])


class ReplaySource:
    """Replay a recording made by :class:`Recorder`: iterating yields ``{robot_name: FrameBundle}`` per tick.

    The constructor refuses (RecordingError) a missing directory, a missing or unparsable manifest, a
    foreign format or an unsupported version. Broken ticks are found while iterating: with ``strict``
    iteration raises at the first one; otherwise the error is appended to :attr:`errors` (reset at the
    start of each pass) and iteration stops. Either way every good tick before it has been yielded.
    """

    def __init__(self, rec_dir: str | os.PathLike[str], strict: bool = True) -> None:
        self.rec_dir = Path(rec_dir)
        self.strict = strict
        self.errors: list[RecordingError] = []
        where = f"recording {self.rec_dir}"
        if not self.rec_dir.is_dir():
            raise RecordingError(f"{where}: no such directory", path=self.rec_dir)
        mpath = self.rec_dir / MANIFEST
        if not mpath.is_file():
            raise RecordingError(f"{where}: {MANIFEST} is missing", path=mpath)
        try:
            manifest = json.loads(mpath.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise RecordingError(f"{where}: {MANIFEST} cannot be parsed ({e})", path=mpath) from e
        if not isinstance(manifest, dict):
            raise RecordingError(f"{where}: {MANIFEST} is not a JSON object", path=mpath)
        fmt = manifest.get("format")
        if fmt != FORMAT:
            raise RecordingError(f"{where}: {MANIFEST} has format {fmt!r}, not a {FORMAT!r} recording", path=mpath)
        version = manifest.get("version")
        if version != VERSION or isinstance(version, bool):
            raise RecordingError(f"{where}: {MANIFEST} has unsupported version {version!r} "
                                 f"(this reader supports version {VERSION})", path=mpath)
        try:
            self.cameras: dict[str, dict[str, CameraInfo]] = {
                r: {c: camera_info_from_dict(d) for c, d in cams.items()} for r, cams in manifest["cameras"].items()}
            self.robots: list[str] = [str(r) for r in manifest["robots"]]
            self.dt_s: float = float(manifest["dt_s"])
            self.scenario_raw: dict[str, Any] = manifest["scenario_raw"]
            self.rgb_format: str = str(manifest.get("rgb_format", "png"))
        except (KeyError, TypeError, ValueError, AttributeError) as e:
            raise RecordingError(f"{where}: {MANIFEST} is malformed ({type(e).__name__}: {e})", path=mpath) from e
        self.manifest: dict[str, Any] = manifest
        self.complete: bool = bool(manifest.get("complete", False))
        n = manifest.get("n_ticks")
        self.n_ticks_manifest: int | None = n if isinstance(n, int) and not isinstance(n, bool) else None
        self.index_path = self.rec_dir / INDEX
        if not self.index_path.is_file():
            raise RecordingError(f"{where}: {INDEX} is missing", path=self.index_path)

    def __repr__(self) -> str:
        return f"ReplaySource({str(self.rec_dir)!r}, robots={self.robots}, complete={self.complete})"

    def _err(self, msg: str, tick: int | None, rel: str, robot: str | None = None,
             camera: str | None = None) -> RecordingError:
        ctx = ""
        if robot is not None:
            ctx = f" (robot {robot!r}, camera {camera!r})" if camera is not None else f" (robot {robot!r})"
        head = f"recording {self.rec_dir}" + ("" if tick is None else f": tick {tick}") + ctx
        return RecordingError(f"{head}: {rel} {msg}", tick=tick, path=self.rec_dir / rel, robot=robot, camera=camera)

    def _index_lines(self) -> Iterator[tuple[int, bytes, bool]]:
        """(line number from 1, text without newline, newline-terminated) for each non-empty index line."""
        with open(self.index_path, "rb") as f:
            for lineno, raw in enumerate(f, start=1):
                terminated = raw.endswith(b"\n")
                text = raw.rstrip(b"\r\n")
                if text.strip():
                    yield lineno, text, terminated

    def __len__(self) -> int:
        """Ticks listed in the index: its readable prefix (a truncated or unparsable line ends the count)."""
        count = 0
        for _lineno, text, _terminated in self._index_lines():
            try:
                json.loads(text)
            except (UnicodeDecodeError, json.JSONDecodeError):
                break
            count += 1
        return count

    def _load_image(self, tick: int, robot: str, camera: str | None, entry: Any, is_depth: bool) -> np.ndarray:
        label = DEPTH_NAME if camera is None else camera
        rel = entry.get("path") if isinstance(entry, dict) else None
        if not isinstance(rel, str) or not all(k in entry for k in ("crc32", "bytes")):
            raise self._err(f"has a malformed file entry {entry!r}", tick, INDEX, robot, label)
        relp = Path(rel)
        if relp.is_absolute() or ".." in relp.parts:
            raise self._err("points outside the recording", tick, rel, robot, label)
        path = self.rec_dir / relp
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            raise self._err("is missing", tick, rel, robot, label) from None
        except OSError as e:
            raise self._err(f"cannot be read ({e})", tick, rel, robot, label) from e
        want = entry["bytes"]
        if len(data) < want:
            raise self._err(f"is truncated ({len(data)} of {want} bytes)", tick, rel, robot, label)
        if len(data) != want:
            raise self._err(f"has the wrong size ({len(data)} bytes, index says {want})", tick, rel, robot, label)
        crc = zlib.crc32(data)
        if crc != entry["crc32"]:
            raise self._err(f"fails its CRC32 check (0x{crc:08x}, index says 0x{int(entry['crc32']):08x})",
                            tick, rel, robot, label)
        img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise self._err("could not be decoded as an image", tick, rel, robot, label)
        shape, dtype = entry.get("shape"), entry.get("dtype")
        if dtype is not None and str(img.dtype) != dtype:
            raise self._err(f"decoded as {img.dtype}, index says {dtype}", tick, rel, robot, label)
        if shape is not None and list(img.shape) != list(shape):
            if img.size == int(np.prod(shape)):
                img = img.reshape(shape)
            else:
                raise self._err(f"decoded with shape {list(img.shape)}, index says {list(shape)}",
                                tick, rel, robot, label)
        if is_depth and img.dtype != np.uint16:
            raise self._err(f"is not a 16-bit depth image (decoded as {img.dtype})", tick, rel, robot, label)
        return img

    def _load_tick(self, tick: int, rec: Any) -> dict[str, FrameBundle]:
        if not isinstance(rec, dict) or not isinstance(rec.get("robots"), dict):
            raise self._err(f"line for tick {tick} is not a tick record", tick, INDEX)
        if rec.get("tick") != tick:
            raise self._err(f"line says tick {rec.get('tick')!r}, expected {tick}", tick, INDEX)
        out: dict[str, FrameBundle] = {}
        for robot, r in rec["robots"].items():
            if not isinstance(r, dict) or not isinstance(r.get("files"), dict) or "meta" not in r:
                raise self._err("has a malformed robot entry", tick, INDEX, robot)
            images = {cam: self._load_image(tick, robot, cam, e, False) for cam, e in r["files"].items()}
            d = r.get("depth")
            depth = None if d is None else depth_from_mm_u16(self._load_image(tick, robot, None, d, True))
            scans = {}
            for name, e in (r.get("scans") or {}).items():
                if not isinstance(e, dict) or "file" not in e or "info" not in e:
                    raise self._err(f"has a malformed scan entry {name!r}", tick, INDEX, robot, name)
                mm = self._load_image(tick, robot, name, e["file"], True)
                try:
                    scans[name] = LaserScan(t=float(e["t"]), info=laser_info_from_dict(e["info"]),
                                            ranges=depth_from_mm_u16(mm.reshape(-1)))
                except (KeyError, TypeError, ValueError) as exc:
                    raise self._err(f"has a malformed scan entry {name!r} ({exc})", tick, INDEX, robot, name) from exc
            try:
                out[robot] = FrameBundle.from_meta(r["meta"], images, depth, scans)
            except (KeyError, TypeError, ValueError, AttributeError) as e:
                raise self._err(f"has a malformed meta ({type(e).__name__}: {e})", tick, INDEX, robot) from e
        return out

    def _ticks(self) -> Iterator[dict[str, FrameBundle]]:
        tick = 0
        for lineno, text, terminated in self._index_lines():
            try:
                rec = json.loads(text)
            except (UnicodeDecodeError, json.JSONDecodeError) as e:
                what = "is truncated" if not terminated else "cannot be parsed"
                raise self._err(f"line {lineno} {what} ({e})", tick, INDEX) from e
            yield self._load_tick(tick, rec)
            tick += 1
        if self.complete and self.n_ticks_manifest is not None and tick != self.n_ticks_manifest:
            raise self._err(f"lists {tick} ticks but {MANIFEST} says the complete recording has "
                            f"{self.n_ticks_manifest}", tick, INDEX)

    def __iter__(self) -> Iterator[dict[str, FrameBundle]]:
        self.errors = []
        it = self._ticks()
        while True:
            try:
                bundles = next(it)
            except StopIteration:
                return
            except RecordingError as e:
                self.errors.append(e)
                if self.strict:
                    raise
                return
            yield bundles


def open_stream(path: str | os.PathLike[str], strict: bool = True) -> ReplaySource:
    """Open a recording directory (or its manifest.json) for replay."""
    p = Path(path)
    if p.name == MANIFEST and p.is_file():
        p = p.parent
    return ReplaySource(p, strict=strict)


def _disk_bytes(root: Path) -> tuple[int, int]:
    total = files = 0
    for dirpath, _dirs, names in os.walk(root):
        for name in names:
            try:
                total += os.stat(os.path.join(dirpath, name)).st_size
                files += 1
            except OSError:
                pass
    return total, files


def summarise(rec_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """What a CLI prints about a recording (without decoding any image). Raises RecordingError like ReplaySource."""
    src = open_stream(rec_dir, strict=False)
    ticks = len(src)
    size, n_files = _disk_bytes(src.rec_dir)
    return {
        "path": str(src.rec_dir), "format": src.manifest["format"], "version": src.manifest["version"],
        "created_by": src.manifest.get("created_by"), "complete": src.complete,
        "ticks": ticks, "n_ticks_manifest": src.n_ticks_manifest, "dt_s": src.dt_s, "duration_s": ticks * src.dt_s,
        "robots": list(src.robots), "cameras": {r: list(c) for r, c in src.cameras.items()},
        "rgb_format": src.rgb_format, "bytes_on_disk": size, "files": n_files,
        "error": src.manifest.get("error"),
    }
