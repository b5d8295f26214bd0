"""The service's state and logic behind the routes, one small service per concern:
:class:`~cleave.api.services.patterns.Patterns`, :class:`~cleave.api.services.meshes.Meshes`
and :class:`~cleave.api.services.results.Results` (composed by :class:`~cleave.api.core.Core`).
"""
