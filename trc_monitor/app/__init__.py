"""The application layer: one module per use case (replay a bag, simulate a line, run a study,
run a fleet), and the record -> row mappings that their CSV, JSON and Parquet outputs share.

It builds on every layer below (base, comfort, catalog, prediction, simulation, monitor,
storage); the adapters (``cli/``, ``ros/``) sit on top of it. See docs/architecture.md.
"""
