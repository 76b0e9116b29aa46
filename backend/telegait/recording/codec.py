"""Lossless codecs for one 16-bit image plane, identified by a number stored in each chunk.

Measured in ``bench/bench_recording.py`` (results in ``bench/results/recording.md``):
blosc2's bit-shuffle puts the nearly constant high bit planes of depth and IR next to
each other, so a fast entropy-free coder (LZ4) already removes them. The codec id is kept
in every chunk so a later version can add codecs without breaking old files.
"""

from __future__ import annotations

from enum import IntEnum

import blosc2
import numpy as np
from numpy.typing import NDArray

from telegait.recording.errors import CorruptPartError, DecompressionBombError


class Codec(IntEnum):
    """Codec ids of the native format (``docs/recording-format.md``, "Codecs")."""

    RAW = 0
    BLOSC2_BITSHUFFLE_LZ4 = 1
    BLOSC2_BITSHUFFLE_ZSTD = 2


DEFAULT_CODEC = Codec.BLOSC2_BITSHUFFLE_LZ4

_BLOSC2_SETTINGS = {
    Codec.BLOSC2_BITSHUFFLE_LZ4: (blosc2.Codec.LZ4, 1),
    Codec.BLOSC2_BITSHUFFLE_ZSTD: (blosc2.Codec.ZSTD, 1),
}


def encode_plane(image: NDArray[np.uint16], codec: Codec) -> bytes:
    """Compress one image losslessly.

    Parameters
    ----------
    image : ndarray of shape (H, W), uint16
    codec : Codec

    Returns
    -------
    bytes
        The encoded plane; :func:`decode_plane` with the same shape gives ``image`` back.
    """
    little = np.ascontiguousarray(image, dtype="<u2")
    if codec is Codec.RAW:
        return little.tobytes()
    coder, level = _BLOSC2_SETTINGS[codec]
    return blosc2.compress2(
        little,
        codec=coder,
        clevel=level,
        filters=[blosc2.Filter.BITSHUFFLE],
        typesize=2,
        nthreads=1,
    )


def decode_plane(
    blob: bytes | memoryview, codec: Codec, height: int, width: int
) -> NDArray[np.uint16]:
    """Decode one plane written by :func:`encode_plane`.

    The decoded size the blob declares is checked against ``height * width * 2`` before
    anything is decompressed, so a crafted blob cannot make the reader allocate more.

    Parameters
    ----------
    blob : bytes
    codec : Codec
    height, width : int
        The image size the plane must have.

    Returns
    -------
    ndarray of shape (height, width), uint16

    Raises
    ------
    DecompressionBombError
        If the blob declares a decoded size other than the image size.
    CorruptPartError
        If the blob cannot be decoded.
    """
    n_bytes = height * width * 2
    if codec is Codec.RAW:
        if len(blob) != n_bytes:
            raise CorruptPartError(
                f"raw plane holds {len(blob)} bytes, expected {n_bytes} for {height}x{width}"
            )
        return np.frombuffer(blob, dtype="<u2").reshape(height, width).astype(np.uint16)
    try:
        declared_bytes, compressed_bytes, _ = blosc2.get_cbuffer_sizes(blob)
    except Exception as exc:  # blosc2 raises bare RuntimeError/ValueError on junk
        raise CorruptPartError(f"plane is not a valid blosc2 buffer ({exc})") from None
    if declared_bytes != n_bytes:
        raise DecompressionBombError(
            f"plane declares {declared_bytes} decoded bytes, but a {height}x{width} uint16 "
            f"image has {n_bytes}: refusing to decompress"
        )
    if compressed_bytes != len(blob):
        raise CorruptPartError(
            f"plane declares {compressed_bytes} compressed bytes but holds {len(blob)}"
        )
    image = np.empty((height, width), dtype="<u2")
    try:
        blosc2.decompress2(blob, dst=image, nthreads=1)
    except Exception as exc:  # corrupt compressed stream inside a well-formed header
        raise CorruptPartError(f"plane does not decompress ({exc})") from None
    return image.astype(np.uint16, copy=False)
