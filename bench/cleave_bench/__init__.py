"""Cleave's benchmarks: ``cleave-bench fracture|patterns|service|swap|table``.

A development tool, kept out of the service's packages. Every benchmark measures its
baseline in the same run, interleaved with Cleave's side, and writes JSON that records
the samples, the commit, the machine and the library versions.
"""
