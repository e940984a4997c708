"""NeuroCERIL: imitation learning by hypothetico-deductive causal inference on a
programmable attractor neural network.

The package follows the data path, one sub-package a stage, each importing only the
stages before it:

* :mod:`neuroceril.formats` -- the files people write and read: the LISP reader, demos,
  knowledge bases, explanation trees, the paper's Table 1, the bundled data;
* :mod:`neuroceril.vm` -- the neural LISP virtual machine: program images, microcode, the
  interpreter, the builder and the three backends (neural, emulated, check);
* :mod:`neuroceril.inference` -- a demonstration and a KB in, the most parsimonious
  explanation out: the inference program on the machine, the exhaustive baseline, and the
  explanation as text, JSON or a picture;
* :mod:`neuroceril.robot` -- the Baxter-style world, its four primitives, plan refinement,
  argument kinds and the CERIL/SMILE transcript importer;
* :mod:`neuroceril.experiments` -- the Table 1 battery, the network sweeps, the short- and
  long-term memory experiments and the task runner;
* :mod:`neuroceril.cli` -- the ``neuroceril`` command.

The attractor engine itself is the C++ module ``neuroceril_cpp``.
"""
