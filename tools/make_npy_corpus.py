"""Writes the seed corpus of the NPY fuzz target, tests/fuzz/npy/: what numpy
writes for our two record dtypes (versions 1.0, 2.0, 3.0, other spellings
numpy reads) and the malformed headers numpy rejects, each named for what it
is. Run once to (re)make the seeds; `make fuzz` adds what libFuzzer finds."""

from __future__ import annotations

import io
import struct
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from harness.particles import particle_dtype  # noqa: E402

FOLDER = Path(__file__).resolve().parents[1] / "tests" / "fuzz" / "npy"


def records(precision: str, n: int = 3) -> np.ndarray:
    particles = np.zeros(n, particle_dtype(precision))
    particles["id"] = np.arange(n)[::-1]
    particles["x"], particles["y"] = np.linspace(0.1, 0.9, n), 0.5
    particles["vx"], particles["rho"] = -1.5, 1000.0
    return particles


def numpy_bytes(array: np.ndarray, version: tuple[int, int] | None = None) -> bytes:
    stream = io.BytesIO()
    np.lib.format.write_array(stream, array, version=version, allow_pickle=False)
    return stream.getvalue()


def with_header(header: str, data: bytes, version: tuple[int, int] = (1, 0)) -> bytes:
    """A file with this header text (padded to 64 bytes with its newline) before data."""
    text = header.encode("latin1")
    size = 2 if version[0] == 1 else 4
    padding = (-(6 + 2 + size + len(text) + 1)) % 64
    text += b" " * padding + b"\n"
    return b"\x93NUMPY" + bytes(version) + struct.pack("<H" if size == 2 else "<I", len(text)) + text + data


def descr(float_type: str, id_type: str = "<u4", quote: str = "'") -> str:
    fields = [("id", id_type)] + [(name, float_type) for name in ("x", "y", "vx", "vy", "rho")]
    return "[" + ", ".join(f"({quote}{name}{quote}, {quote}{kind}{quote})" for name, kind in fields) + "]"


def main() -> None:
    FOLDER.mkdir(parents=True, exist_ok=True)
    seeds: dict[str, bytes] = {}
    for precision, kind in (("float", "<f4"), ("double", "<f8")):
        data = records(precision).tobytes()
        for version in ((1, 0), (2, 0), (3, 0)):
            seeds[f"numpy-{precision}-v{version[0]}.npy"] = numpy_bytes(records(precision), version)
        seeds[f"numpy-{precision}-one.npy"] = numpy_bytes(records(precision, 1))
        seeds[f"numpy-{precision}-empty.npy"] = numpy_bytes(records(precision, 0))
        seeds[f"numpy-{precision}-frames.npy"] = numpy_bytes(np.stack([records(precision)] * 2))
        native = kind.replace("<", "=")
        seeds[f"spelled-{precision}-native-order.npy"] = with_header(
            f"{{'descr': {descr(native, '=u4')}, 'fortran_order': False, 'shape': (3,), }}", data)
        seeds[f"spelled-{precision}-pipe-u4.npy"] = with_header(
            f"{{'descr': {descr(kind, '|u4')}, 'fortran_order': False, 'shape': (3,), }}", data)
        seeds[f"spelled-{precision}-fortran-1d.npy"] = with_header(
            f"{{'descr': {descr(kind)}, 'fortran_order': True, 'shape': (3,), }}", data)
        seeds[f"spelled-{precision}-keys-reordered.npy"] = with_header(
            f'{{"shape": (3,), "fortran_order": False, "descr": {descr(kind, quote=chr(34))}}}', data)
        seeds[f"spelled-{precision}-spaces.npy"] = with_header(
            f"{{ 'descr' :\n {descr(kind)} ,\t'fortran_order' : False , 'shape' : ( 3 , ) }}", data)
    data = records("float").tobytes()
    good = descr("<f4")
    bad = {
        "bad-negative-shape.npy": f"{{'descr': {good}, 'fortran_order': False, 'shape': (-18446744073709551610,), }}",
        "bad-leading-zero-shape.npy": f"{{'descr': {good}, 'fortran_order': False, 'shape': (03,), }}",
        "bad-int-not-tuple-shape.npy": f"{{'descr': {good}, 'fortran_order': False, 'shape': (3), }}",
        "bad-junk-after-shape.npy": f"{{'descr': {good}, 'fortran_order': False, 'shape': (3,)junk, }}",
        "bad-junk-after-dict.npy": f"{{'descr': {good}, 'fortran_order': False, 'shape': (3,), }} x",
        "bad-unknown-key.npy": f"{{'descr': {good}, 'fortran_order': False, 'shape': (3,), 'extra': 1}}",
        "bad-missing-key.npy": f"{{'descr': {good}, 'shape': (3,), }}",
        "semantic-big-endian.npy": f"{{'descr': {descr('>f4')}, 'fortran_order': False, 'shape': (3,), }}",
        "bad-fortran-order-word.npy": f"{{'descr': {good}, 'fortran_order': Falsey, 'shape': (3,), }}",
        "bad-control-characters.npy": "{'descr': '\x1b[31m<f4\x07', 'fortran_order': False, 'shape': (3,), }",
        "exception-duplicate-key.npy": f"{{'descr': {good}, 'fortran_order': False, 'shape': (3,), 'shape': (3,)}}",
        "exception-hex-shape.npy": f"{{'descr': {good}, 'fortran_order': False, 'shape': (0x3,), }}",
    }
    for name, header in bad.items():
        seeds[name] = with_header(header, data)
    seeds["exception-underscore-shape.npy"] = with_header(
        f"{{'descr': {good}, 'fortran_order': False, 'shape': (1_0,), }}", records("float", 10).tobytes())
    header = f"{{'descr': {good}, 'fortran_order': False, 'shape': (3,), }}"
    seeds["bad-version-1.1.npy"] = with_header(header, data, (1, 1))
    seeds["bad-version-2.1.npy"] = with_header(header, data, (2, 1))
    seeds["bad-truncated-data.npy"] = with_header(header, data[:-5])
    seeds["bad-no-magic.npy"] = b"NOTNUMPY" + data
    nan = records("float")
    nan["vx"][1] = np.nan
    seeds["semantic-non-finite.npy"] = numpy_bytes(nan)
    huge = records("double")
    huge["x"][0] = 1e39
    seeds["semantic-double-beyond-float.npy"] = numpy_bytes(huge)
    duplicate = records("float")
    duplicate["id"] = 0
    seeds["semantic-duplicate-ids.npy"] = numpy_bytes(duplicate)
    for name, content in seeds.items():
        (FOLDER / name).write_bytes(content)
    print(f"wrote {len(seeds)} seeds to {FOLDER}")


if __name__ == "__main__":
    main()
