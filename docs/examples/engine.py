"""Store a pattern as a one-step attractor in a region of the engine, then recall it
from a cue with 400 of its 4,096 units flipped.

Run from anywhere: ``python3 docs/examples/engine.py``.
"""

import neuroceril_cpp as nc

net = nc.Network(seed=1)
mem = net.add_region("mem", 4096)
net.add_connection("mem_auto", "mem", "mem", kind="auto")
p = net.pattern("mem")
mem.set_output(p)
net.learn("mem_auto")  # one-step attractor
cue = p.copy()
cue[:400] *= -1
mem.set_output(cue)
net.converge("mem_auto")
assert (mem.output == p).all()
print("recalled from", int((cue != p).sum()), "flipped units")
