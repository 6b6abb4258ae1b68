"""The SDF row format: header words, opcodes, march outcomes and the errors (layout in :mod:`raylab.geometry.sdf`).
"""


# ---- row layout -------------------------------------------------------------------------
SDF_HEADER = 18
SDF_VERSION = 1
SDF_ROW = 64
SDF_STACK = 32      # value stack size of the interpreter
SDF_PSTACK = 16     # point stack size of the interpreter

H_N, H_VDEPTH, H_PDEPTH, H_EPS_REL, H_EPS_ABS, H_MAX_STEPS, H_OMEGA = 0, 1, 2, 3, 4, 5, 6
H_NORMAL_MODE, H_NORMAL_H, H_DEBUG, H_LIP_TOL, H_VIOL_COUNT, H_VIOL_P, H_VIOL_RATIO = 7, 8, 9, 10, 11, 12, 15
H_SLACK, H_VERSION = 16, 17

# ---- opcodes ----------------------------------------------------------------------------
OP_END = 0
OP_SPHERE = 1
OP_BOX = 2
OP_ROUNDBOX = 3
OP_TORUS = 4
OP_PLANE = 5
OP_CAPSULE = 6
OP_MANDELBULB = 7
OP_MENGER = 8
OP_UNION = 20
OP_INTERSECT = 21
OP_SUBTRACT = 22
OP_SMOOTH_UNION = 23
OP_ROUND = 24
OP_SHELL = 25
OP_SCALE_DIST = 26
OP_PUSH_AFFINE = 40
OP_POP_AFFINE = 41
OP_PUSH_REPEAT = 42
OP_POP_REPEAT = 43

# number of parameters after each opcode; (value-stack pops, pushes); point-stack change
_NPARAM = {OP_SPHERE: 1, OP_BOX: 3, OP_ROUNDBOX: 4, OP_TORUS: 2, OP_PLANE: 4, OP_CAPSULE: 7,
           OP_MANDELBULB: 3, OP_MENGER: 1, OP_UNION: 0, OP_INTERSECT: 0, OP_SUBTRACT: 0,
           OP_SMOOTH_UNION: 1, OP_ROUND: 1, OP_SHELL: 1, OP_SCALE_DIST: 1, OP_PUSH_AFFINE: 12,
           OP_POP_AFFINE: 1, OP_PUSH_REPEAT: 6, OP_POP_REPEAT: 6}
_LEAVES = (OP_SPHERE, OP_BOX, OP_ROUNDBOX, OP_TORUS, OP_PLANE, OP_CAPSULE, OP_MANDELBULB, OP_MENGER)
_BINARY = (OP_UNION, OP_INTERSECT, OP_SUBTRACT, OP_SMOOTH_UNION)
_UNARY = (OP_ROUND, OP_SHELL, OP_SCALE_DIST)

STATUS_MISS, STATUS_HIT, STATUS_MAX_STEPS, STATUS_NOT_BOUND = 0, 1, 2, 3

NORMAL_CENTRAL, NORMAL_TETRA = 0, 1


class SDFError(ValueError):
    """An SDF program or parameter is malformed (bad shape parameter, stack too deep, ...)."""


class SDFBoundError(SDFError):
    """The distance function is not a bound: a step overshoots the surface or the Lipschitz
    constant exceeds 1, so sphere tracing would skip surfaces (Lecture §5; [Hart96] §2)."""
