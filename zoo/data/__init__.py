"""What the systems' datamodules share: the cache, the splits, the samplers, the shape specs.

- :mod:`zoo.data.cache`: the one cache under every datamodule (content-addressed, checksummed,
  atomic folders of arrays) and the process pool that fills them;
- :mod:`zoo.data.split_data`: splits held in memory, seeded resumable training order,
  evaluation shards per process;
- :mod:`zoo.data.samplers`: data order that survives a kill and splits across processes;
- :mod:`zoo.data.shape_specs`: which shapes make each split (procedural families and seeds, or
  a user's mesh files), for every system whose data are shapes.

The datamodules themselves live with their systems (``zoo/systems/<name>/``). This package
imports nothing heavy, so that the processes of a preparation pool start without Lightning.
"""

from typing import Any

from zoo.moved import moved_name


def __getattr__(name: str) -> Any:  # zoo.datamodules, aliased here, exported these before 0.2.0
    return moved_name("zoo.datamodules", name)
