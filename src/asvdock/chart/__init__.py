"""Drawing primitives on matplotlib axes: the harbour as a chart, the vessel, its thrust (used by the
environments' rendering and by every figure and animation)."""
