"""The fixed sparse pattern of a constraint set and the scatter of element blocks into it (numba).

Total Lagrangian: the element and supply-face dof tables never change, so each constraint set
builds its free-free CSR pattern, and the position of every element-matrix entry in it, once;
assembling is then a gather-add of the element blocks into the CSR data array.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def scatter(blocks, pos, data):
    """data[pos[e,i,j]] += blocks[e,i,j] for pos >= 0 (fixed CSR pattern)."""
    ne, n = blocks.shape[0], blocks.shape[1]
    for e in range(ne):
        for i in range(n):
            for j in range(n):
                t = pos[e, i, j]
                if t >= 0:
                    data[t] += blocks[e, i, j]


@njit(cache=True)
def scatter_vector(blocks, edofs, out):
    """out[edofs[e,i]] += blocks[e,i]."""
    ne, n = blocks.shape[0], blocks.shape[1]
    for e in range(ne):
        for i in range(n):
            out[edofs[e, i]] += blocks[e, i]


@njit(cache=True)
def _cell_table(tE, tF):
    """The element and facet node tables as one (nel + nf, width) table; shorter rows repeat their
    nodes (a node listed twice in a cell couples nothing new)."""
    w = max(tE.shape[1], tF.shape[1])
    cells = np.empty((tE.shape[0] + tF.shape[0], w), dtype=np.int64)
    for r in range(cells.shape[0]):
        for a in range(w):
            cells[r, a] = tE[r, a % tE.shape[1]] if r < tE.shape[0] else \
                tF[r - tE.shape[0], a % tF.shape[1]]
    return cells


@njit(cache=True)
def _visit_neighbours(n, n2c_ptr, n2c, cells, mark, out, start, write):
    """Count (and, if write, store from out[start] on) the nodes sharing a cell with node n that
    are not yet marked for n; marks them."""
    c = 0
    for t in range(n2c_ptr[n], n2c_ptr[n + 1]):
        for m in cells[n2c[t]]:
            if mark[m] != n:
                mark[m] = n
                if write:
                    out[start + c] = m
                c += 1
    return c


@njit(cache=True)
def _node_neighbours(cells, nnodes):
    """Sorted neighbour lists (CSR: ptr, nbr) of the nodes through a cell table."""
    deg = np.zeros(nnodes + 1, dtype=np.int64)
    for m in cells.ravel():
        deg[m + 1] += 1
    n2c_ptr = np.cumsum(deg)
    n2c = np.empty(n2c_ptr[-1], dtype=np.int64)     # node -> cells (once per listing)
    fill = n2c_ptr[:-1].copy()
    for r in range(cells.shape[0]):
        for m in cells[r]:
            n2c[fill[m]] = r
            fill[m] += 1
    mark = np.full(nnodes, -1, dtype=np.int64)
    ptr = np.zeros(nnodes + 1, dtype=np.int64)
    for n in range(nnodes):
        ptr[n + 1] = ptr[n] + _visit_neighbours(n, n2c_ptr, n2c, cells, mark, ptr, 0, False)
    nbr = np.empty(ptr[-1], dtype=np.int64)
    mark[:] = -1
    for n in range(nnodes):
        _visit_neighbours(n, n2c_ptr, n2c, cells, mark, nbr, ptr[n], True)
        nbr[ptr[n]:ptr[n + 1]] = np.sort(nbr[ptr[n]:ptr[n + 1]])
    return ptr, nbr


@njit(cache=True)
def _positions(edofs, gidx, ndn, ptr, nbr, nbr_off, indptr, pos):
    """pos[e,i,j] = CSR position of (gidx[edofs[e,i]], gidx[edofs[e,j]]), -1 if either is fixed."""
    for e in range(edofs.shape[0]):
        for i in range(edofs.shape[1]):
            di = edofs[e, i]
            r = gidx[di]
            n = di // ndn
            for j in range(edofs.shape[1]):
                dj = edofs[e, j]
                c = gidx[dj]
                if r < 0 or c < 0:
                    pos[e, i, j] = -1
                    continue
                m = dj // ndn
                lo, hi = ptr[n], ptr[n + 1] - 1
                while lo < hi:                       # binary search of m in the sorted neighbours
                    mid = (lo + hi) // 2
                    if nbr[mid] < m:
                        lo = mid + 1
                    else:
                        hi = mid
                k = nbr_off[lo]
                for cc in range(dj % ndn):
                    if gidx[m * ndn + cc] >= 0:
                        k += 1
                pos[e, i, j] = indptr[r] + k


@njit(cache=True)
def csr_pattern(tE, tF, edofs, fdofs, gidx, nnodes, ndn, nfree):
    """Free-free CSR pattern (indptr, indices; sorted, int32) of the element and facet dof tables
    and the position of every element/facet-matrix entry in it (int64, -1 at fixed dofs).

    The same pattern as the sorted unique (row, column) pairs of all element blocks: dofs of two
    nodes couple when the nodes share an element or facet; `gidx` maps a dof to its free index
    (or -1); dofs are node-major with `ndn` per node."""
    ptr, nbr = _node_neighbours(_cell_table(tE, tF), nnodes)
    nfree_node = np.zeros(nnodes, dtype=np.int64)
    for n in range(nnodes):
        for c in range(ndn):
            if gidx[n * ndn + c] >= 0:
                nfree_node[n] += 1
    nbr_off = np.empty(nbr.size, dtype=np.int64)
    rowlen = np.zeros(nnodes, dtype=np.int64)
    for n in range(nnodes):
        s = 0
        for t in range(ptr[n], ptr[n + 1]):
            nbr_off[t] = s
            s += nfree_node[nbr[t]]
        rowlen[n] = s
    indptr = np.zeros(nfree + 1, dtype=np.int64)
    for d in range(nnodes * ndn):
        r = gidx[d]
        if r >= 0:
            indptr[r + 1] = rowlen[d // ndn]
    for r in range(nfree):
        indptr[r + 1] += indptr[r]
    indices = np.empty(indptr[nfree], dtype=np.int32)
    for d in range(nnodes * ndn):
        r = gidx[d]
        if r < 0:
            continue
        n = d // ndn
        k = indptr[r]
        for t in range(ptr[n], ptr[n + 1]):
            m = nbr[t]
            for c in range(ndn):
                g = gidx[m * ndn + c]
                if g >= 0:
                    indices[k] = g
                    k += 1
    pos_e = np.empty(edofs.shape + (edofs.shape[1],), dtype=np.int64)
    pos_f = np.empty(fdofs.shape + (fdofs.shape[1],), dtype=np.int64)
    _positions(edofs, gidx, ndn, ptr, nbr, nbr_off, indptr, pos_e)
    _positions(fdofs, gidx, ndn, ptr, nbr, nbr_off, indptr, pos_f)
    return indptr.astype(np.int32), indices, pos_e, pos_f
