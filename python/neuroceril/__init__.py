"""NeuroCERIL: hypothetico-deductive causal inference for imitation learning.

Pure-Python parts: the LISP reader (:mod:`.reader`), demo and KB file formats
(:mod:`.demo`, :mod:`.kb`), the CERIL/SMILE transcript importer (:mod:`.importer`), the
symbolic parsimonious-covering baseline (:mod:`.baseline`) and the paper's Table 1
(:mod:`.paper`).
"""
