"""Python's side of the parse workload: compile a file to bytecode without running it."""

import sys

with open(sys.argv[1]) as f:
    compile(f.read(), sys.argv[1], "exec")
