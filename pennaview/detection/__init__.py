"""Detection: aponeurosis and fascicle line detection inside a region (arrays in, dataclasses out)."""

__all__: list[str] = []
