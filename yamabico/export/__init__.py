"""Exporters: a yamabico log in the formats other tools read (the trace only, like replay/).

``perfetto``: a Perfetto trace (``.pftrace``) of the kernel's timeline, one streaming pass.
"""
