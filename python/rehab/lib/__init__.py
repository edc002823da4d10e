"""The native module (_rehab) and the install layout beside it: ../bin/rehab, ../share/rehab."""
