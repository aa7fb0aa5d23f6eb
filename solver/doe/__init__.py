"""Designs of experiments, datasets and the parallel runner (issue 10; SPEC §7).

- :mod:`solver.doe.designs`: samplers (Latin hypercube, full factorial, uniform random,
  ends-dense warps) in barrel-normalized coordinates and their mapping to collar states;
- :mod:`solver.doe.dataset`: generation of force datasets, the ``ssv-dataset`` file
  (``docs/dataset_format.md``), its reader (refuses another bearing's dataset);
- :mod:`solver.doe.runner`: the one parallel runner (Dask; resumable chunks).
"""

from solver.doe.dataset import (
    DEFAULT_CHUNK,
    ROW_STATUSES,
    Dataset,
    DatasetError,
    Generation,
    evaluate_chunk,
    file_sha256,
    generate_dataset,
    parts_dir_of,
    read_dataset,
    write_dataset,
)
from solver.doe.designs import (
    DESIGN_KINDS,
    DesignPart,
    DesignPoints,
    DesignSpace,
    build_design,
    concat_designs,
    explicit_design,
    full_factorial,
    latin_hypercube,
    parse_design,
    uniform_random,
)
from solver.doe.runner import SERIAL, Chunk, RunnerError, RunResult, run_chunks

__all__ = [
    "DEFAULT_CHUNK",
    "DESIGN_KINDS",
    "SERIAL",
    "Chunk",
    "Dataset",
    "DatasetError",
    "DesignPart",
    "DesignPoints",
    "DesignSpace",
    "Generation",
    "ROW_STATUSES",
    "RunResult",
    "RunnerError",
    "build_design",
    "concat_designs",
    "evaluate_chunk",
    "explicit_design",
    "file_sha256",
    "full_factorial",
    "generate_dataset",
    "latin_hypercube",
    "parse_design",
    "parts_dir_of",
    "read_dataset",
    "run_chunks",
    "uniform_random",
    "write_dataset",
]
