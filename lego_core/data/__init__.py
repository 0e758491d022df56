"""Training data for the CVAE: worlds and problems (``problems``), generation (``generate``), and the
on-disk dataset format (``dataset``: ``load_dataset``, ``save_dataset``, ``DatasetError``), and the generated
training maps (``map_families``: the ``genmap`` domain)."""
from lego_core.data import map_families as _map_families  # noqa: F401 - registers the "genmap" domain
from lego_core.data.dataset import Dataset, DatasetError, load_dataset, save_dataset

__all__ = ["Dataset", "DatasetError", "load_dataset", "save_dataset"]
