"""Contact-GraspNet proposals: the cgn-pytorch 0.4.3 network re-implemented in pure PyTorch, plus conversion
of saved NVlabs results. Importing this package does not import torch; the network loads on first use.

Public API: :class:`ContactGraspNetAdapter` (plugin kind ``proposal``, name ``contact-graspnet``) and
:func:`register`. Lower-level pieces: ``inference.predict`` / ``inference.load_network`` (raw outputs),
``convert.cgn_to_tcp`` / ``convert.load_saved_result``.
"""

from .adapter import ContactGraspNetAdapter, register

__all__ = ["ContactGraspNetAdapter", "register"]
