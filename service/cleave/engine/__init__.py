"""The fracture engine: an aligned pattern × a prepared mesh → closed fragments with
physics data (library API; the CLI and the HTTP service call it)."""

from cleave.engine._gc import freeze_heap
from cleave.engine._parallel import engine_threads, set_engine_threads, single_threaded_blas
from cleave.engine.fracture import FractureStream, as_source, fracture, fracture_stream
from cleave.engine.model import SCHEMA_VERSION, FractureResult, Fragment
from cleave.engine.options import FractureOptions
from cleave.engine.placement.align import Alignment, align
from cleave.engine.request import ENGINE_VERSION, FractureRequest, result_id
from cleave.engine.source.surface import INTERIOR_MATERIAL, Source

single_threaded_blas()  # the engine's own threads split the work (see _parallel)

__all__ = [
    "ENGINE_VERSION",
    "INTERIOR_MATERIAL",
    "SCHEMA_VERSION",
    "Alignment",
    "FractureOptions",
    "FractureRequest",
    "FractureResult",
    "FractureStream",
    "Fragment",
    "Source",
    "align",
    "as_source",
    "engine_threads",
    "fracture",
    "fracture_stream",
    "freeze_heap",
    "result_id",
    "set_engine_threads",
]
