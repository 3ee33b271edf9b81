"""Building a capability map (resumable), and the cached build-or-load used by the main job."""

from __future__ import annotations

import dataclasses
import os
import pathlib
import shutil
import time

import numpy as np

from arplace_drake import kinematics
from arplace_drake.cache import cached_map_path
from arplace_drake.capability_map.analytic import analytic_bits
from arplace_drake.capability_map.chunks import ChunkStore
from arplace_drake.capability_map.config import CapabilityMapConfig, CapabilityMapError, map_hash
from arplace_drake.capability_map.drake_ik import DrakeIk, drake_chunk
from arplace_drake.capability_map.layout import Layout, resolve_extent
from arplace_drake.capability_map.map import CapabilityMap
from arplace_drake.capability_map.numeric import in_reach, numeric_bits, numeric_chunk, numeric_ik, reach_of_samples
from arplace_drake.capability_map.pool import run_jobs
from arplace_drake.capability_map.symmetry import fill_by_turn, slab_chunks
from arplace_drake.errors import ConfigError
from arplace_drake.files import FileError, check_output_file
from arplace_drake.progress import Progress


def arm_reach(config: CapabilityMapConfig) -> float:
    """The arm's reach, metres.

    The arm's reach: the closed form's; for the numeric backend the farthest of its
    forward-kinematics samples plus ``numeric_margin``; for the drake backend the chain's
    proven bound (its link lengths summed).
    """
    if config.backend == "analytic":
        return kinematics.POWERCUBE_ARM.reach
    if config.backend == "numeric":
        return reach_of_samples(numeric_ik(config)) + config.numeric_margin
    return DrakeIk(config).reach_bound


# The most memory a build's bits may take, bytes, however much the machine has: the bits are
# one byte per frame while building, workers and the packed copy come on top, and a map this
# large (4 G frames) is far beyond any useful resolution (a 5 cm map of a 1.3 m arm: 0.4 G).
MAX_BUILD_BYTES = 4 << 30


def available_memory() -> int:
    """Bytes of memory a build may use: a quarter of what the system has free, at most MAX_BUILD_BYTES."""
    try:
        for line in pathlib.Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return min(int(line.split()[1]) * 1024 // 4, MAX_BUILD_BYTES)
    except (OSError, ValueError, IndexError):
        pass
    return 2 << 30


def check_memory(layout: Layout) -> None:
    """Refuses a build whose bits (one byte per frame while building) would not fit in memory."""
    need = layout.n_voxels * layout.config.n_points * layout.config.n_rolls
    have = available_memory()
    if need > have:
        c = layout.config
        raise ConfigError(
            f"a map of {c.voxel_size:g} m voxels, {c.n_points} points and {c.n_rolls} rolls in a "
            f"{2 * layout.extent:.2f} m cube has {need / 1e9:.1f} G frames, and its build needs "
            f"{need / 2**30:.1f} GiB of memory ({have / 2**30:.1f} GiB available); use larger voxels, "
            f"fewer points or rolls, or a smaller extent"
        )


def check_output(path: pathlib.Path) -> None:
    """Refuses a map file path that cannot be written, before any work is done."""
    try:
        check_output_file(path, "the map")
    except FileError as e:
        raise ConfigError(f"{e} (e.g. {path / 'capmap.npz'})" if path.is_dir() else str(e)) from None


def drake_jobs(config: CapabilityMapConfig, chunks: list, todo) -> dict:
    """The drake backend's job (config, voxels, seed) of each chunk index in todo."""
    cfg = dataclasses.asdict(config)
    return {i: (cfg, chunks[i], config.random_seed + i) for i in todo}


def build(
    config: CapabilityMapConfig | None = None,
    *,
    workdir: str | os.PathLike | None = None,
    workers: int = 0,
    chunk_voxels: int = 0,
    quiet: bool = True,
    stage: str = "",
) -> CapabilityMap:
    """Builds a map.

    Args:
        config: what to build (defaults: 5 cm voxels, 200 points, 12 rolls, analytic).
        workdir: a folder for finished chunks; a build killed and started again with the
            same folder and config continues where it stopped.
        workers: processes for the drake and numeric backends (0: one per core; 1: this process,
            the numeric backend on numba's threads).
        chunk_voxels: voxels per chunk (0: automatic).
        quiet: no progress bar.
        stage: the progress line's label (default: "capability map (<backend>)").
    """
    config = (config or CapabilityMapConfig()).validate()
    if config.self_collision and config.backend != "numeric":
        raise ConfigError(f"self_collision is checked by the numeric backend only, not the {config.backend} one")
    digest = map_hash(config)
    reach = arm_reach(config)
    extent = resolve_extent(config, reach)
    layout = Layout(config, extent)
    check_memory(layout)
    t0 = time.perf_counter()
    if not chunk_voxels:
        # numeric and drake: a row of voxels along z, so that each voxel warm-starts the next.
        chunk_voxels = 4000 if config.backend == "analytic" else layout.n_side
    P, K = config.n_points, config.n_rolls
    bits = np.zeros((layout.n_voxels, P, K), bool)
    done = np.zeros(layout.n_voxels, bool)
    work = ChunkStore(workdir, digest) if workdir is not None else None
    if work is not None:
        for first, chunk in work.load_all(layout.n_voxels, P * K):
            bits[first : first + len(chunk)] = chunk
            done[first : first + len(chunk)] = True
    if config.turns_symmetric:  # one slab solved, the rest filled by turning (symmetry.py)
        chunks = [c for c in slab_chunks(layout, chunk_voxels) if not done[c].all()]
    else:
        starts = [s for s in range(0, layout.n_voxels, chunk_voxels) if not done[s : s + chunk_voxels].all()]
        chunks = [np.arange(s, min(s + chunk_voxels, layout.n_voxels)) for s in starts]
    # The work of a chunk: its voxels in reach (those whose sphere lies wholly beyond need no
    # IK). The progress counts it, so that the time left is estimated from the work left.
    if config.backend == "numeric":
        weights = [int(in_reach(layout, numeric_ik(config), c, config.numeric_margin).sum()) for c in chunks]
    else:
        weights = [int(np.sum(np.linalg.norm(layout.centres(c), axis=1) <= reach + layout.radius)) for c in chunks]
    label = f"{stage} ({config.backend})" if stage else f"capability map ({config.backend})"
    with Progress(label, sum(weights), unit="voxels in reach", quiet=quiet) as bar:

        def finish(i, chunk_bits):
            bits[chunks[i]] = chunk_bits
            if work is not None:
                work.save(int(chunks[i][0]), chunk_bits)
            bar.update(weights[i])

        for i in (i for i in range(len(chunks)) if weights[i] == 0):
            finish(i, np.zeros((len(chunks[i]), P, K), bool))
        todo = [i for i in range(len(chunks)) if weights[i] > 0]
        if config.backend == "analytic":
            for i in todo:
                finish(i, analytic_bits(layout, chunks[i]))
        elif config.backend == "numeric" and (workers or os.cpu_count() or 1) == 1:
            for i in todo:
                finish(i, numeric_bits(config, layout, chunks[i]))
        elif config.backend == "numeric":
            cfg = dataclasses.asdict(config)
            run_jobs(numeric_chunk, {i: (cfg, extent, chunks[i]) for i in todo}, finish, workers)
        else:
            run_jobs(drake_chunk, drake_jobs(config, chunks, todo), finish, workers)
        if config.turns_symmetric:
            fill_by_turn(config, extent, bits)
        bar.summary = f"D_max {100.0 * bits.any(axis=2).mean(axis=1).max():.1f} %"
    elapsed = time.perf_counter() - t0 + (work.previous_seconds() if work else 0.0)
    m = CapabilityMap(config, np.packbits(bits.reshape(-1)), digest=digest, build_seconds=elapsed, extent=extent)
    if work is not None:
        work.record_seconds(elapsed)
    return m


def build_or_load(
    path: str | os.PathLike | None,
    config: CapabilityMapConfig | None = None,
    *,
    quiet: bool = True,
    workers: int = 0,
    chunk_voxels: int = 0,
    cache_dir: str | os.PathLike | None = None,
    stage: str = "",
) -> CapabilityMap:
    """The map at path if it matches config and the model files; else the cache's, else builds it.

    With ``cache_dir`` (:mod:`arplace_drake.cache`), a map of the same hash built for another
    output folder is copied to path instead of being built again, and a map built here is kept
    there too. A killed build resumes from ``<path>.partial/`` (or the cache's partial folder).
    With no path the map lives in the cache alone (nothing is written elsewhere).
    """
    config = (config or CapabilityMapConfig()).validate()
    if path is None and cache_dir is None:
        raise ValueError("build_or_load needs a path, a cache_dir or both")
    digest = map_hash(config)
    path = pathlib.Path(path) if path is not None else cached_map_path(cache_dir, digest)
    check_output(path)
    if (m := _load_matching(path, config, digest)) is not None:
        return m
    cached = cached_map_path(cache_dir, digest) if cache_dir is not None else None
    if cached is not None and (m := _load_matching(cached, config, digest)) is not None:
        m.save(path)
        return m
    target = cached if cached is not None else path
    work = target.with_name(target.name + ".partial")
    m = build(config, workdir=work, quiet=quiet, workers=workers, chunk_voxels=chunk_voxels, stage=stage)
    m.save(target)
    if target != path:
        m.save(path)
    shutil.rmtree(work, ignore_errors=True)
    return m


def _load_matching(path: pathlib.Path, config: CapabilityMapConfig, digest: str) -> CapabilityMap | None:
    """The map at path if it is the map of config (hash digest, from the files as they are now); else None.

    The file's own config may name another folder's copy of the same model (a robot imported
    twice, a cache shared by output folders): its hash, not its paths, says whether it is this
    map, and it is returned with config. A missing or damaged file is None (rebuilt; the old file
    is replaced only when the new one is done).
    """
    if not path.exists():
        return None
    try:
        m = CapabilityMap.load(path, check_hash=False)
    except CapabilityMapError:
        return None
    if m.hash != digest:
        return None
    return m.use_config(config)  # config names the files here
