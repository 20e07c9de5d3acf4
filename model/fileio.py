"""Small file primitives shared by every reader and writer in the engine.

Writing: a file is written under a temporary name in the same folder, flushed and fsynced, then
renamed over the target with os.replace, so a reader sees either the old bytes or the new, never
half (user-chosen outputs go through model.outputs, which also refuses dangerous targets).

Reading untrusted files, with limits checked before the work: only regular files (a FIFO or a
device would block or never end), a byte budget, JSON parsed with a bounded nesting depth and
bounded number lengths (no RecursionError, no 5,000-digit integers), images whose pixel count is
read from the header before decoding (no decompression bombs), and .npz members whose shape and
size are read from their headers before any array is allocated.
"""
from __future__ import annotations

import io
import json
import math
import os
import re
import stat
import tempfile
import zipfile
import zlib
from pathlib import Path
from collections.abc import Mapping
from typing import Any

import numpy as np


def fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write_bytes(path: str | os.PathLike, data: bytes, *, durable: bool = True) -> None:
    """`data` as the file at `path`, all or nothing; `durable`: on disk before returning (the
    file and its folder fsynced). A cache that only needs all-or-nothing passes False: no
    fsync to wait for."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            if durable:
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    if durable:
        fsync_dir(path.parent)


def atomic_write_json(path: str | os.PathLike, obj: Any) -> None:
    atomic_write_bytes(path, (json.dumps(obj, indent=1, sort_keys=False) + "\n").encode("utf-8"))


# ---- limits on what is read ----------------------------------------------------------------
MAX_JSON_BYTES = 64 * 1024 * 1024
MAX_JSON_DEPTH = 64            # labels/regions/characters nest 4-5 levels deep
MAX_NUMBER_CHARS = 40          # a frame index or a coordinate needs far fewer digits
MAX_IMAGE_PIXELS = 40_000_000  # an 8K frame is 33 Mpx
MAX_NPZ_BYTES = 1024 ** 3      # what an .npz may expand to by default (a trained model is tens of MB)


class JsonLimitError(ValueError):
    """JSON that is too large, nested too deeply, or holds a number too long or not finite."""


class NpzError(ValueError):
    """An .npz that is damaged, pickled, or larger / shaped other than expected."""


def open_regular(path: str | os.PathLike, error: type[Exception], what: str) -> int:
    """A read-only descriptor of `path`, which must be a regular file (followed through
    symlinks). Opened non-blocking, so a FIFO is refused instead of hanging the reader."""
    path = Path(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0) \
        | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(path, flags)
    except OSError as err:
        raise error(f"{path}: cannot read {what} ({err.strerror or err})") from None
    try:
        mode = os.fstat(fd).st_mode
    except OSError as err:
        os.close(fd)
        raise error(f"{path}: cannot read {what} ({err.strerror or err})") from None
    if not stat.S_ISREG(mode):
        os.close(fd)
        kind = "a folder" if stat.S_ISDIR(mode) else "not a regular file (a pipe, device or socket)"
        raise error(f"{path}: is {kind}; {what} must be a regular file")
    return fd


def check_regular_file(path: str | os.PathLike, error: type[Exception], what: str) -> Path:
    """`path` when it is a regular file; `error` (one line) otherwise, without blocking."""
    os.close(open_regular(path, error, what))
    return Path(path)


def read_regular_bytes(path: str | os.PathLike, error: type[Exception], what: str,
                       max_bytes: int = MAX_JSON_BYTES) -> bytes:
    """The bytes of a regular file of at most `max_bytes`; `error` naming it otherwise."""
    fd = open_regular(path, error, what)
    try:
        size = os.fstat(fd).st_size
        if size > max_bytes:
            raise error(f"{path}: {size} bytes is too large for {what} (at most {max_bytes})")
        chunks, total = [], 0
        while True:
            chunk = os.read(fd, 1 << 20)
            if not chunk:
                break
            total += len(chunk)
            if total > max_bytes:
                raise error(f"{path}: too large for {what} (at most {max_bytes} bytes)")
            chunks.append(chunk)
        return b"".join(chunks)
    except OSError as err:
        raise error(f"{path}: cannot read {what} ({err.strerror or err})") from None
    finally:
        os.close(fd)


_JSON_STRING = re.compile(r'"(?:[^"\\]|\\.)*"', re.S)
_LONG_NUMBER = re.compile(r"[0-9.eE+\-]{%d,}" % (MAX_NUMBER_CHARS + 1))
_OPENERS = np.zeros(128, np.int8)
_OPENERS[[ord("["), ord("{")]] = 1
_OPENERS[[ord("]"), ord("}")]] = -1


def _check_json_shape(text: str, max_depth: int) -> None:
    """Depth and number lengths from the text with its strings blanked: no recursion."""
    bare = _JSON_STRING.sub('""', text)
    if _LONG_NUMBER.search(bare):
        raise JsonLimitError(f"a number longer than {MAX_NUMBER_CHARS} characters")
    codes = np.frombuffer(bare.encode("ascii", "replace"), np.uint8)
    if codes.size:
        depth = np.cumsum(_OPENERS[codes & 127], dtype=np.int64)
        if depth.max() > max_depth:
            raise JsonLimitError(f"nested deeper than {max_depth} levels")


def _limited_int(digits: str) -> int:
    if len(digits) > MAX_NUMBER_CHARS:
        raise JsonLimitError(f"a number longer than {MAX_NUMBER_CHARS} characters")
    return int(digits)


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise JsonLimitError(f"the number {text[:20]} is not finite")
    return value


def _no_constant(name: str) -> Any:
    raise JsonLimitError(f"{name} is not a JSON number")


def parse_json(text: str | bytes, *, max_depth: int = MAX_JSON_DEPTH) -> Any:
    """json.loads with limits: JsonLimitError (a ValueError) for a document nested deeper than
    `max_depth`, a number longer than MAX_NUMBER_CHARS, NaN/Infinity or an overflowing float;
    json.JSONDecodeError / UnicodeDecodeError for what is not JSON."""
    if isinstance(text, bytes):
        text = text.decode("utf-8")
    _check_json_shape(text, max_depth)
    try:
        return json.loads(text, parse_int=_limited_int, parse_float=_finite_float,
                          parse_constant=_no_constant)
    except RecursionError:  # cannot happen after the depth check; kept as a last guard
        raise JsonLimitError(f"nested deeper than {max_depth} levels") from None


def read_json(path: str | os.PathLike, error: type[Exception], what: str, *,
              max_bytes: int = MAX_JSON_BYTES, max_depth: int = MAX_JSON_DEPTH) -> Any:
    """The parsed JSON of `path` (a regular file, within the limits); anything else raises
    `error` with one line naming the file and `what` it should hold ("the labels")."""
    path = Path(path)
    data = read_regular_bytes(path, error, what, max_bytes)
    try:
        return parse_json(data, max_depth=max_depth)
    except JsonLimitError as err:
        raise error(f"{path}: refused as {what}: {err}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise error(f"{path}: not valid JSON ({err})") from None


def read_image(source: str | os.PathLike | bytes, error: type[Exception], what: str = "image", *,
               mode: str | None = None, max_pixels: int = MAX_IMAGE_PIXELS) -> np.ndarray:
    """An image file (or its bytes) as a uint8 array, converted to `mode` ("L", "RGB", "RGBA")
    when given. Its size is read from the header first: more than `max_pixels` is refused before
    anything is decoded. Non-regular files are refused (no FIFO hang)."""
    from PIL import Image, UnidentifiedImageError
    name = "image bytes" if isinstance(source, bytes) else str(source)
    data = source if isinstance(source, bytes) else read_regular_bytes(source, error, what, 1 << 31)
    try:
        with Image.open(io.BytesIO(data)) as img:
            w, h = img.size
            if w * h > max_pixels or w <= 0 or h <= 0:
                raise error(f"{name}: {what} is {w}x{h} pixels, more than the {max_pixels} "
                            "allowed")
            img.load()
            if mode is not None and img.mode != mode:
                img = img.convert(mode)
            return np.asarray(img, np.uint8).copy()
    except error:
        raise
    except Image.DecompressionBombError:
        raise error(f"{name}: {what} has more than the {max_pixels} pixels allowed") from None
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as err:
        raise error(f"{name}: cannot decode {what} ({type(err).__name__}: {str(err)[:120]})") from None


TOO_MANY_PIXELS = (-1, -1)   # image_size's answer for a header beyond even Pillow's bomb limit


def image_size(data: bytes) -> tuple[int, int] | None:
    """(w, h) from an image's header without decoding it; TOO_MANY_PIXELS when Pillow refuses
    it as a decompression bomb; None when Pillow does not know the format."""
    from PIL import Image
    try:
        with Image.open(io.BytesIO(data)) as img:
            return img.size
    except Image.DecompressionBombError:
        return TOO_MANY_PIXELS
    except Exception:  # noqa: BLE001 - anything unidentified is simply "unknown"
        return None


def too_many_pixels(size: tuple[int, int] | None, max_pixels: int = MAX_IMAGE_PIXELS) -> bool:
    return size is not None and (size == TOO_MANY_PIXELS or size[0] * size[1] > max_pixels)


def json_safe(value: Any) -> Any:
    """NaN and infinities -> None, recursively, so the value is strict JSON (the project
    manifest is)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """Serialise arrays to .npz bytes; refuses object arrays (they would need pickle)."""
    for k, a in arrays.items():
        if np.asarray(a).dtype.hasobject:
            raise TypeError(f"array {k!r} has dtype object; only plain numeric arrays are stored")
    buf = io.BytesIO()
    np.savez(buf, **{k: np.asarray(a) for k, a in arrays.items()})
    return buf.getvalue()


def load_npz(source: str | os.PathLike | bytes, *,
             expected: Mapping[str, tuple[int | None, ...]] | None = None,
             max_bytes: int = MAX_NPZ_BYTES) -> dict[str, np.ndarray]:
    """Every array of an .npz, without pickle. Each member's header is read first: an object
    dtype, a shape other than `expected[name]` (None = any length on that axis) or arrays
    expanding to more than `max_bytes` in total raise NpzError before anything is allocated;
    so do damaged zips. A missing file raises OSError."""
    if not isinstance(source, bytes):
        source = Path(source).read_bytes()
    if source.startswith(b"\x93NUMPY"):
        _refuse_npy(source)
    try:
        with zipfile.ZipFile(io.BytesIO(source)) as archive:
            return _read_npz_members(archive, expected or {}, max_bytes, source)
    except NpzError:
        raise
    except (zipfile.BadZipFile, zlib.error, EOFError, KeyError, ValueError, OSError,
            IndexError, TypeError, SyntaxError, NotImplementedError) as err:
        raise NpzError(f"damaged .npz ({type(err).__name__}: {str(err)[:120]})") from None


def _refuse_npy(source: bytes) -> None:
    """A bare .npy where an .npz belongs: named for what it is (a pickled array, or the wrong
    kind of file), never loaded."""
    try:
        member = io.BytesIO(source)
        version = np.lib.format.read_magic(member)
        reader = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                  else np.lib.format.read_array_header_2_0)
        dtype = reader(member)[2]
    except (ValueError, EOFError, SyntaxError, TypeError) as err:
        raise NpzError(f"damaged .npy header ({type(err).__name__})") from None
    if dtype.hasobject:
        raise NpzError("holds Python objects (a pickled object array), which is refused")
    raise NpzError("a single .npy array, not an .npz archive")


def _read_npz_members(archive: zipfile.ZipFile, expected: Mapping[str, tuple], max_bytes: int,
                      source: bytes) -> dict[str, np.ndarray]:
    """The members' arrays, each header checked before its data is read (so the arrays read
    never exceed `max_bytes` in all), in one pass: np.load would parse every header again
    (measured 3.6 → 1.8 ms a model file). A stored member (np.savez: no compression) is read
    straight from `source`, the archive's bytes, its CRC checked as zipfile would: zipfile's
    chunked reads cost 2.5 of the 4.9 ms a 1.2 MB archive took."""
    arrays, total = {}, 0
    for info in archive.infolist():
        name = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
        stored = _stored_member(source, info)
        with (io.BytesIO(stored[:NPY_HEADER_MAX]) if stored is not None else archive.open(info)) as member:
            version = np.lib.format.read_magic(member)
            reader = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                      else np.lib.format.read_array_header_2_0)
            shape, fortran, dtype = reader(member)
            _check_npz_member(name, shape, dtype, expected)
            count = math.prod(shape)
            total += count * dtype.itemsize
            if total > max_bytes:
                raise NpzError(f"its arrays expand to more than {max_bytes} bytes")
            if stored is None:
                data = member.read(count * dtype.itemsize)
            else:
                offset = member.tell()
                data = stored[offset:offset + count * dtype.itemsize]
        if len(data) != count * dtype.itemsize:
            raise NpzError(f"damaged .npz (array {name!r} is truncated)")
        flat = np.frombuffer(data, dtype=dtype, count=count).copy()   # owned and writable
        arrays[name] = flat.reshape(shape[::-1]).T if fortran else flat.reshape(shape)
    return arrays


# An .npy header is at most this long (numpy refuses longer ones by default), magic included.
NPY_HEADER_MAX = 10_000 + 16
_LOCAL_HEADER = 30   # bytes of a zip local file header before its name and extra field


def _stored_member(source: bytes, info: zipfile.ZipInfo) -> memoryview | None:
    """The data of an uncompressed, unencrypted member as a view of the archive's bytes, its
    CRC checked (NpzError if it does not match); None for any other member (zipfile reads it)."""
    if info.compress_type != zipfile.ZIP_STORED or info.flag_bits & 0x1:
        return None
    start = info.header_offset
    header = source[start:start + _LOCAL_HEADER]
    if len(header) != _LOCAL_HEADER or header[:4] != b"PK\x03\x04":
        return None
    begin = start + _LOCAL_HEADER + int.from_bytes(header[26:28], "little") \
        + int.from_bytes(header[28:30], "little")
    data = memoryview(source)[begin:begin + info.compress_size]
    if len(data) != info.compress_size or info.compress_size != info.file_size:
        return None
    if zlib.crc32(data) != info.CRC:
        raise NpzError(f"damaged .npz (bad CRC of {info.filename!r})")
    return data


def _check_npz_member(name: str, shape: tuple, dtype: np.dtype, expected: Mapping[str, tuple]) -> None:
    if dtype.hasobject:
        raise NpzError(f"array {name!r} holds Python objects (pickle), which is refused")
    want = expected.get(name)
    if want is not None and (len(shape) != len(want)
                             or any(w is not None and w != s for w, s in zip(want, shape))):
        shown = "(" + ", ".join("n" if w is None else str(w) for w in want) + ")"
        raise NpzError(f"array {name!r} has shape {shape}, expected {shown}")
