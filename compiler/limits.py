"""The compiler's own limits (docs/language.md, "Limits"), and the Python recursion they need.

Every pass walks the expression tree by recursion. So that no input of any size can exhaust
Python's stack, a tree is never deeper than MAX_DEPTH: the parser refuses source that nests
deeper (before anything recurses on it), and the passes that make a tree deeper than their input
(expand: a let's bindings; inline: call bodies; infer: variadic operators and unrolled folds;
simplify: substituted values) have the result measured, without recursion, before the next pass
walks it (walk.check_depth). A pass uses a few Python frames per level of the tree, so the
pipeline runs with room for FRAMES_PER_LEVEL frames a level (pipeline.recursion_room).
"""

from __future__ import annotations

MAX_CALL_DEPTH = 0xFFFF  # psc compile --max-depth: the header's max_depth, as the VM's loader takes it
MAX_DEPTH_DEFAULT = 16  # its default

MAX_DEPTH = 1000  # levels of nesting, in the source's parentheses and in every pass's tree
MAX_NODES = 250_000  # expressions made by inlining calls and unrolling folds: stops exponential growth early
MAX_VALUE = 0xFFFF  # scalars in one value, and parts of its shape: the VM's stack holds no more
FRAMES_PER_LEVEL = 12  # the Python frames one level of the tree may take in the deepest-recursing pass
TOO_DEEP = (f"this expression nests more than {MAX_DEPTH} levels deep once calls are inlined and operators of "
            "many arguments, let bindings and fold are unrolled (the compiler's limit)")
TOO_LARGE = (f"the program grows to more than {MAX_NODES} expressions here once calls are inlined and fold is "
             "unrolled (the compiler's limit; the VM's 65535 bytes of code would not hold it)")
