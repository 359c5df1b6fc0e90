"""dct-drake: constrained servo tracking of moving targets on Drake.

The numpy core (``primitive``, ``selector``, ``poses``, ``demos``, ``metrics``) imports
without building any Drake Diagram; ``dct_drake.systems`` holds the thin LeafSystem adapters.
"""

__version__ = "0.1.0"
