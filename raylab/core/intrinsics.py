"""Small LLVM-level helpers for kernels: stacks on the machine stack, raw pointers, prefetch, bit casts.

Every layer may import this module (it imports only Numba and llvmlite): the traversals of
:mod:`raylab.accel` (BVH, BVH4, kd-tree) keep their stacks here and read the scene through raw
pointers, and :mod:`raylab.geometry.offset` moves a point by units in the last place through the
bit casts.

* :func:`stack_i32`, :func:`stack_i64`, :func:`stack_f64`: a fixed-size 1-D array on the machine
  stack (LLVM ``alloca``): no heap allocation, no reference count, so a kernel using one can be
  compiled without the Numba runtime (``_nrt=False``);
* :func:`data_ptr`, :func:`data_ptr_f32`: the data pointer of a C-contiguous array (one machine
  word instead of an array's 7–9 per call);
* :func:`prefetch`: ``llvm.prefetch`` of ``ptr[index]``;
* :func:`f64_bits`, :func:`bits_f64`: reinterpret float64 ↔ int64 (C++ ``float_as_int``);
* :func:`fetch_add`: an atomic add on an int64 array element (a work queue's counter).
"""
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


# ---- fixed-size stacks on the machine stack ------------------------------------------------------

def _stack_array_codegen(dtype, size):
    arrty = types.Array(dtype, 1, "C")

    def codegen(context, builder, signature, args):
        from numba.np.arrayobj import make_array, populate_array
        elty = context.get_value_type(dtype)
        ptr = cgutils.alloca_once(builder, elty, size=size)
        ary = make_array(arrty)(context, builder)
        itemsize = context.get_abi_sizeof(elty)
        intp = types.intp
        populate_array(ary, data=ptr, shape=[context.get_constant(intp, size)],
                       strides=[context.get_constant(intp, itemsize)],
                       itemsize=context.get_constant(intp, itemsize), meminfo=None)
        return ary._getvalue()

    return arrty, codegen


@intrinsic
def stack_i32(typingctx, n):
    """``stack_i32(n)``: an uninitialised 1-D int32 array of ``n`` elements (an integer literal)
    on the machine stack.

    An LLVM ``alloca`` in the function's entry block, valid until the function returns: no heap
    allocation and no reference count (the array has no meminfo), so a traversal stack costs
    nothing per ray and the kernel can be compiled without the Numba runtime (``_nrt=False``).
    """
    if not isinstance(n, types.IntegerLiteral):
        return None
    arrty, codegen = _stack_array_codegen(types.int32, int(n.literal_value))
    return arrty(n), codegen


@intrinsic
def stack_i64(typingctx, n):
    """``stack_i64(n)``: as :func:`stack_i32`, int64."""
    if not isinstance(n, types.IntegerLiteral):
        return None
    arrty, codegen = _stack_array_codegen(types.int64, int(n.literal_value))
    return arrty(n), codegen


@intrinsic
def stack_f64(typingctx, n):
    """``stack_f64(n)``: as :func:`stack_i32`, float64."""
    if not isinstance(n, types.IntegerLiteral):
        return None
    arrty, codegen = _stack_array_codegen(types.float64, int(n.literal_value))
    return arrty(n), codegen


# ---- raw pointers ----------------------------------------------------------------------------------

@intrinsic
def data_ptr(typingctx, arr):
    """Raw data pointer of a C-contiguous array, indexable in kernels (``ptr[i]``).

    A Numba array argument costs 7–9 machine words per call and a NamedTuple of them is passed
    field by field; the BVH query passes one word per array instead. The caller must keep the
    array alive for the duration of the call (true for scene arrays).
    """
    if not isinstance(arr, types.Array) or arr.layout != "C":
        return None
    sig = types.CPointer(arr.dtype)(arr)

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        return ary.data

    return sig, codegen


@intrinsic
def data_ptr_f32(typingctx, arr):
    """The data pointer of a C-contiguous int32 array read as float32 (the boxes of a
    :mod:`BVH4 <raylab.accel.wide>` node row share its int32 buffer)."""
    if not isinstance(arr, types.Array) or arr.layout != "C" or arr.dtype != types.int32:
        return None
    sig = types.CPointer(types.float32)(arr)

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        return builder.bitcast(ary.data, ir.FloatType().as_pointer())

    return sig, codegen


@intrinsic
def prefetch(typingctx, ptr, index):
    """Hint the CPU to fetch the cache line of ``ptr[index]`` (LLVM ``llvm.prefetch``: read,
    keep in all levels). Never faults, so an address past the end is harmless."""
    if not isinstance(ptr, types.CPointer):
        return None
    sig = types.void(ptr, index)

    def codegen(context, builder, signature, args):
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]),
                                            "llvm.prefetch.p0")
        p = builder.bitcast(builder.gep(args[0], [args[1]]), i8p)
        builder.call(fn, [p, ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)])
        return context.get_dummy_value()

    return sig, codegen


# ---- bit casts ------------------------------------------------------------------------------------

@intrinsic
def f64_bits(typingctx, x):
    """Reinterpret a float64 as int64 (C++ ``float_as_int``)."""
    if not isinstance(x, types.Float):
        return None

    def codegen(context, builder, signature, args):
        v = context.cast(builder, args[0], signature.args[0], types.float64)
        return builder.bitcast(v, ir.IntType(64))

    return types.int64(x), codegen


@intrinsic
def bits_f64(typingctx, i):
    """Reinterpret an int64 as float64 (C++ ``int_as_float``)."""
    if not isinstance(i, types.Integer):
        return None

    def codegen(context, builder, signature, args):
        v = context.cast(builder, args[0], signature.args[0], types.int64)
        return builder.bitcast(v, ir.DoubleType())

    return types.float64(i), codegen


# ---- atomics ---------------------------------------------------------------------------------------

@intrinsic
def fetch_add(typingctx, arr, index, value):
    """``fetch_add(arr, i, v)``: add ``v`` to the int64 element ``arr[i]`` atomically and return
    the value it had (LLVM ``atomicrmw add``, sequentially consistent): the shared counter of a
    work queue whose threads run compiled code (:func:`raylab._jit.parallel_blocks`)."""
    if not (isinstance(arr, types.Array) and arr.dtype == types.int64 and isinstance(index, types.Integer)
            and isinstance(value, types.Integer)):
        return None

    def codegen(context, builder, signature, args):
        a, i, v = args
        ary = context.make_array(signature.args[0])(context, builder, a)
        i = context.cast(builder, i, signature.args[1], types.intp)
        v = context.cast(builder, v, signature.args[2], types.int64)
        ptr = cgutils.get_item_pointer(context, builder, signature.args[0], ary, [i])
        return builder.atomic_rmw("add", ptr, v, "seq_cst")

    return types.int64(arr, index, value), codegen
