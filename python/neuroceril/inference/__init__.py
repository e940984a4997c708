"""Inference: a demonstration and a knowledge base in, the most parsimonious explanation out.

:mod:`.infer` compiles the KB and the inference program (``lisp/ceril.lisp``) into one
machine program, feeds it the demonstration and reads the explanation trees back
(:class:`~neuroceril.inference.infer.Inference`); :mod:`.baseline` is the exhaustive
parsimonious-covering baseline that checks it without a machine; :mod:`.explainer` shows
an explanation as text, JSON or a timeline picture. Uses :mod:`neuroceril.formats` and
:mod:`neuroceril.vm`.
"""
