"""The lab: benchmarks, studies and probes of the system (not installed; run from the repository root)."""
