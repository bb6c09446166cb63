"""The bottom layer: value types, codes and conversions every other layer may import.

Nothing here imports another ``trc_monitor`` package except ``errors`` and ``_validate``.
"""
