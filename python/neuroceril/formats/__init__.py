"""Formats: the files NeuroCERIL reads and writes, with errors at file:line:col.

Takes text (LISP source, ``.demo``, ``.kb``, ``.tree`` files); returns typed values
(:class:`~neuroceril.formats.demo.Demo`, :class:`~neuroceril.formats.kb.KB`,
:class:`~neuroceril.formats.explanation.Tree`) or raises
:class:`~neuroceril.formats.errors.FormatError` naming the place. Also the paper's
Table 1 as data (:mod:`.paper`) and where the bundled demos, KBs and LISP live
(:mod:`.data`). Imports no other stage.
"""
