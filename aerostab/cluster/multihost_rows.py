"""The rows of a multi-host round (:mod:`aerostab.cluster.multihost`): what each process sends of its
chunk in one ``process_allgather``, as fixed-size bytes, exact to the bit.

A row is :data:`HEADER_WORDS` int64 words (status, realisations, compute time [ns], compile events),
then each field of the job's ``output_fields`` padded to the chunk size's rows (a finished chunk),
or the UTF-8 text of an error. Its layout (:func:`layout_of`) is plain data, sent beside the pickled
job. Importing this module imports no JAX.
"""

import math

IDLE, DONE, FAILED, ABORT = 0, 1, 2, 3  # the status word of a row
HEADER_WORDS = 4  # int64 words of a row: status, realisations, compute time [ns], compile events


def layout_of(job) -> tuple:
    """``(chunk size, ((name, shape, dtype), …))`` of the rows of ``job``'s chunks (its
    ``output_fields``): plain data, sent beside the pickled job, so that a worker that cannot unpickle
    the job still knows its rows' size."""
    import numpy as np

    fields = tuple((name, tuple(shape), np.dtype(dtype).str) for name, (shape, dtype) in job.output_fields().items())
    return int(job.chunk_size), fields


def row_bytes(layout) -> int:
    import numpy as np

    chunk_size, fields = layout
    per_realisation = sum(math.prod(shape) * np.dtype(dtype).itemsize for _, shape, dtype in fields)
    return 8 * HEADER_WORDS + int(chunk_size) * per_realisation


def pack(status: int, layout, arrays=None, count=0, compute_s=0.0, compile_events=0, text=""):
    """One process's row of a round: the header words, then each field of ``layout`` (:func:`layout_of`)
    padded to the chunk size's rows."""
    import numpy as np

    chunk_size, fields = layout
    row = np.zeros(row_bytes(layout), dtype=np.uint8)
    header = np.array([status, count, round(compute_s * 1e9), compile_events], dtype=np.int64)
    row[: 8 * HEADER_WORDS] = header.view(np.uint8)
    at = 8 * HEADER_WORDS
    if arrays is not None:
        for name, shape, dtype in fields:
            size = int(chunk_size) * math.prod(shape) * np.dtype(dtype).itemsize
            values = np.ascontiguousarray(arrays[name], dtype=dtype).view(np.uint8).reshape(-1)
            row[at : at + values.size] = values
            at += size
    elif text:
        encoded = text.encode("utf-8", errors="replace")[: row.size - at]
        row[at : at + len(encoded)] = np.frombuffer(encoded, dtype=np.uint8)
    return row


def unpack(row, layout) -> tuple[dict, dict | None, str]:
    """``(header, arrays, text)`` of a row of :func:`pack` (arrays for a finished chunk, text for an error)."""
    import numpy as np

    chunk_size, fields = layout
    words = row[: 8 * HEADER_WORDS].view(np.int64)
    header = dict(status=int(words[0]), count=int(words[1]), compute_s=words[2] / 1e9, compile_events=int(words[3]))
    at, count = 8 * HEADER_WORDS, header["count"]
    if header["status"] == DONE:
        arrays = {}
        for name, shape, dtype in fields:
            itemsize = math.prod(shape) * np.dtype(dtype).itemsize
            arrays[name] = row[at : at + count * itemsize].view(dtype).reshape(count, *shape).copy()
            at += int(chunk_size) * itemsize
        return header, arrays, ""
    if header["status"] != FAILED:
        return header, None, ""
    return header, None, bytes(row[at:]).rstrip(b"\0").decode("utf-8", errors="replace")
