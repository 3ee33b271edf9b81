"""Finished chunks of a map build on disk, so that a killed build resumes where it stopped.

Each chunk carries a SHA-256 checksum over the build's hash (the arm model and the map's
config), its first voxel, its shape and its packed bits, written by the builder; a chunk
whose checksum does not match (damaged, left by another build, or written by hand) is deleted
and built again, so a resumed build never takes bits it did not compute for this config.
"""

from __future__ import annotations

import hashlib
import io
import json
import pathlib
import zipfile

import numpy as np

from arplace_drake.files import atomic_write


class ChunkStore:
    """Finished chunks of a build on disk, so that a killed build resumes."""

    def __init__(self, folder, digest: str):
        self.folder = pathlib.Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        meta = self.folder / "meta.json"
        if meta.exists():
            try:
                old = json.loads(meta.read_text())
            except (OSError, json.JSONDecodeError):
                old = {}
            if old.get("hash") != digest:
                # A different build: its chunks are of no use here.
                for p in self.folder.glob("chunk_*.np[yz]"):
                    p.unlink()
                old = {}
        else:
            old = {}
        self._seconds = float(old.get("seconds", 0.0))
        atomic_write(meta, json.dumps({"hash": digest, "seconds": self._seconds}).encode())
        self.digest = digest

    def load_all(self, n_voxels: int, frames_per_voxel: int) -> list:
        """(first voxel, bits (V, P, K)) of every readable chunk; a damaged chunk is deleted and redone."""
        out = []
        for p in sorted(self.folder.glob("chunk_*.npz")):
            try:
                first = int(p.stem.split("_")[1])
                with np.load(p, allow_pickle=False) as z:
                    shape = tuple(int(v) for v in z["shape"])
                    if (
                        len(shape) != 3
                        or shape[1] * shape[2] != frames_per_voxel
                        or not 0 <= first < first + shape[0] <= n_voxels
                    ):
                        raise ValueError("shape")
                    packed = z["packed"]
                    if str(z["checksum"]) != self.checksum(first, shape, packed):
                        raise ValueError("checksum")
                    bits = np.unpackbits(packed, count=int(np.prod(shape))).astype(bool).reshape(shape)
                out.append((first, bits))
            except (ValueError, OSError, EOFError, KeyError, zipfile.BadZipFile):
                p.unlink()
        return out

    def save(self, first: int, bits: np.ndarray) -> None:
        """Stores the bits of the chunk starting at voxel ``first`` (packed, compressed)."""
        buf = io.BytesIO()
        packed = np.packbits(bits.reshape(-1))
        np.savez_compressed(
            buf, packed=packed, shape=np.array(bits.shape), checksum=np.array(self.checksum(first, bits.shape, packed))
        )
        atomic_write(self.folder / f"chunk_{first:08d}.npz", buf.getvalue())

    def checksum(self, first: int, shape, packed: np.ndarray) -> str:
        """The checksum of a chunk of this build: over the build's hash, first voxel, shape and bits."""
        h = hashlib.sha256(self.digest.encode())
        h.update(f"{first}:{tuple(int(v) for v in shape)}".encode())
        h.update(np.ascontiguousarray(packed, dtype=np.uint8).tobytes())
        return h.hexdigest()

    def previous_seconds(self) -> float:
        """Seconds the earlier, interrupted runs of this build took."""
        return self._seconds

    def record_seconds(self, seconds: float) -> None:
        """Records the build's seconds so far."""
        atomic_write(self.folder / "meta.json", json.dumps({"hash": self.digest, "seconds": seconds}).encode())
