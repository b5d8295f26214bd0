"""The shapes of what the client sends and returns, for annotations::

    from cleave_client.types import MeshInfo, FragmentMeta

The service's schemas come from ``openapi/openapi.json`` (generated into ``_openapi.py``);
the fragment stream's frames and stored results, which the description leaves open, are
spelled out in ``_models.py``. All are TypedDicts: the JSON objects themselves, typed.
"""

from cleave_client._models import (
    Bond,
    FragmentMeta,
    Hull,
    ResultInfo,
    StreamHeader,
    StreamTrailer,
)
from cleave_client._openapi import *  # noqa: F403 (every generated schema)
from cleave_client._openapi import __all__ as _schemas

__all__ = [
    "Bond",
    "FragmentMeta",
    "Hull",
    "ResultInfo",
    "StreamHeader",
    "StreamTrailer",
    *_schemas,
]
