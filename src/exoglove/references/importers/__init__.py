"""Importers: each turns one kind of recording into a :class:`~exoglove.references.motion.Demonstration`
or a retargeted :class:`~exoglove.references.motion.ReferenceMotion`."""
