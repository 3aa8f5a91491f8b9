"""Which chunk store for ensembles of 10⁷ realisations: one .npz file per chunk, or zarr arrays (issue 17, item 3).

The driver of ``run_ensemble`` stores every finished chunk as it arrives; the store is also the
checkpoint that ``--resume`` continues from. Two candidates, measured here on the same chunks (the
ensemble's nine per-realisation fields, random values of their dtypes, chunks of ``--chunk``
realisations in the schedule's order):

- ``npz``: what the checkpoints already are, one ``chunk_<start>_<stop>.npz`` per chunk written to
  a temporary name and renamed (a file that exists is complete);
- ``zarr``: a zarr v3 group of one array per field in schedule order, a zarr chunk per ensemble
  chunk, and a ``done`` flag array written after the fields (zarr does not rename into place, so
  the flag marks a complete chunk); with zarr's default compressor (zstd) and without.

For each it reports the time to store one chunk, the files made, the bytes on disk, the time to
read every chunk back (a resume, or assembling the samples) and the time to read one field only
(``alpha_max_rad``: the statistics need no other). Needs ``pip install zarr`` (not a dependency of
aerostab). Run ``python benchmarks/chunk_store.py``; writes ``benchmarks/results/chunk_store.md``.
"""

import argparse
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import cpu_name  # noqa: E402

from aerostab.montecarlo.checkpoints import save_chunk  # noqa: E402
from aerostab.montecarlo.chunk_store import FIELDS  # noqa: E402  (no JAX)


def chunk_arrays(rng, count):
    out = {}
    for name, (shape, dtype) in FIELDS.items():
        if dtype == np.bool_:
            out[name] = rng.random(count) < 0.01
        elif dtype == np.int64:
            out[name] = rng.integers(0, 40, size=count)
        else:
            out[name] = rng.standard_normal((count, *shape))
    return out


def disk_usage(path: Path) -> tuple[int, int]:
    files = [p for p in path.rglob("*") if p.is_file()]
    return len(files), sum(p.stat().st_size for p in files)


def bench_npz(folder, chunks):
    started = time.perf_counter()
    for start, stop, indices, arrays in chunks:
        save_chunk(folder, start, stop, indices, arrays)
    write = time.perf_counter() - started
    started = time.perf_counter()
    for start, stop, _, _ in chunks:
        with np.load(folder / f"chunk_{start}_{stop}.npz") as data:
            [data[name] for name in FIELDS]
    read_all = time.perf_counter() - started
    started = time.perf_counter()
    for start, stop, _, _ in chunks:
        with np.load(folder / f"chunk_{start}_{stop}.npz") as data:
            data["alpha_max_rad"]
    read_one = time.perf_counter() - started
    return write, read_all, read_one


def bench_zarr(folder, chunks, n, chunk, compressed):
    import zarr

    group = zarr.open_group(folder, mode="w")
    options = {} if compressed else {"compressors": None}
    arrays = {
        name: group.create_array(name, shape=(n, *shape), chunks=(chunk, *shape), dtype=dtype, **options)
        for name, (shape, dtype) in FIELDS.items()
    }
    index = group.create_array("indices", shape=(n,), chunks=(chunk,), dtype=np.int64, **options)
    done = group.create_array("done", shape=(-(-n // chunk),), chunks=(1,), dtype=np.bool_, fill_value=False)
    started = time.perf_counter()
    for start, stop, indices, values in chunks:
        for name, array in arrays.items():
            array[start:stop] = values[name]
        index[start:stop] = indices
        done[start // chunk] = True
    write = time.perf_counter() - started
    started = time.perf_counter()
    flags = done[:]
    for start, stop, _, _ in chunks:
        assert flags[start // chunk]
        [array[start:stop] for array in arrays.values()]
    read_all = time.perf_counter() - started
    started = time.perf_counter()
    arrays["alpha_max_rad"][:]
    read_one = time.perf_counter() - started
    return write, read_all, read_one


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--realisations", type=int, default=200_000)
    parser.add_argument("--chunk", type=int, default=512)
    parser.add_argument("--output", default=str(Path(__file__).parent / "results" / "chunk_store.md"))
    args = parser.parse_args(argv)
    n, chunk = args.realisations, args.chunk
    rng = np.random.default_rng(0)
    order = rng.permutation(n)
    chunks = [
        (start, min(start + chunk, n), order[start : start + chunk], chunk_arrays(rng, min(chunk, n - start)))
        for start in range(0, n, chunk)
    ]
    rows = []
    root = Path(tempfile.mkdtemp(prefix="chunk-store-", dir=os.environ.get("TMPDIR")))
    try:
        candidates = [("npz per chunk (the checkpoints)", lambda f: bench_npz(f, chunks))]
        try:
            import zarr

            version = zarr.__version__
            candidates += [
                (f"zarr {version}, zstd", lambda f: bench_zarr(f, chunks, n, chunk, True)),
                (f"zarr {version}, uncompressed", lambda f: bench_zarr(f, chunks, n, chunk, False)),
            ]
        except ImportError:
            print("zarr is not installed (pip install zarr): measuring the npz store only", file=sys.stderr)
        for label, bench in candidates:
            folder = root / label.split()[0]
            folder.mkdir()
            write, read_all, read_one = bench(folder)
            files, size = disk_usage(folder)
            rows.append((label, write, read_all, read_one, files, size))
            print(f"{label}: write {write:.2f} s, read {read_all:.2f} s, one field {read_one:.2f} s, {files} files")
            shutil.rmtree(folder)
    finally:
        shutil.rmtree(root, ignore_errors=True)
    n_chunks = len(chunks)
    scale = 1e7 / n
    lines = [
        "# Chunk store: npz files or zarr (benchmarks/chunk_store.py)",
        "",
        f"CPU: {cpu_name()}, {os.cpu_count()} cores; Python {platform.python_version()}; numpy {np.__version__}.",
        f"Load average at the start: {', '.join(f'{x:.2f}' for x in os.getloadavg())}.",
        "",
        f"{n} realisations in {n_chunks} chunks of {chunk}, the ensemble's nine fields (145 bytes per realisation)."
        " Times are for all chunks; the last columns scale them to 10⁷ realisations.",
        "",
        "| store | store one chunk [ms] | read all back [s] | read α_max only [s] | files | MiB on disk |"
        " files at 10⁷ | store 10⁷ [s] | read 10⁷ back [s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for label, write, read_all, read_one, files, size in rows:
        lines.append(
            f"| {label} | {1e3 * write / n_chunks:.2f} | {read_all:.2f} | {read_one:.2f} | {files} | "
            f"{size / 2**20:.1f} | {files * scale:.0f} | {write * scale:.0f} | {read_all * scale:.0f} |"
        )
    Path(args.output).write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
