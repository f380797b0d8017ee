"""Compiled frontier search for core.nav.explore's FrontierSearch (explore_lite's searchFrom).

:func:`frontier_cells` gives the same cells, in the same order, with group numbers in the same
order as the numpy / scipy.ndimage code in ``FrontierSearch.search_from`` (kept there as the
oracle, ``use_kernels=False``; tests/test_frontier_kernels.py compares both): the free
region reached from the start cell 4-connected (a flood fill instead of labelling the whole
grid), the unknown cells with a free 4-neighbour (frontier candidates) grown 8-connected from
those next to the reached region, numbered by their first cell in raster order as
``ndimage.label`` numbers its components. No threads, ``cache=True``.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def frontier_cells(cells: np.ndarray, free_max: int, start_row: int,
                   start_col: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rows, cols, ids) of the frontier cells of ``cells`` (int16 OccupancyGrid values,
    (height, width)) reachable from the free cell (start_row, start_col), in raster order;
    ``ids`` ranks each cell's frontier by its first cell in raster order (0, 1, ...). Free is
    0..free_max, unknown < 0."""
    h, w = cells.shape
    free = np.zeros((h, w), dtype=np.bool_)
    for r in range(h):
        for c in range(w):
            v = cells[r, c]
            free[r, c] = v >= 0 and v <= free_max
    # the free region of the start, 4-connected
    reached = np.zeros((h, w), dtype=np.bool_)
    stack = np.empty(h * w, dtype=np.int64)
    reached[start_row, start_col] = True
    stack[0] = start_row * w + start_col
    top = 1
    while top > 0:
        top -= 1
        r, c = divmod(stack[top], w)
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            rr, cc = r + dr, c + dc
            if 0 <= rr < h and 0 <= cc < w and free[rr, cc] and not reached[rr, cc]:
                reached[rr, cc] = True
                stack[top] = rr * w + cc
                top += 1
    # candidates: unknown with a free 4-neighbour; met: unknown with a reached 4-neighbour
    candidate = np.zeros((h, w), dtype=np.bool_)
    met = np.zeros((h, w), dtype=np.bool_)
    for r in range(h):
        for c in range(w):
            if cells[r, c] >= 0:
                continue
            for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                rr, cc = r + dr, c + dc
                if 0 <= rr < h and 0 <= cc < w:
                    if free[rr, cc]:
                        candidate[r, c] = True
                    if reached[rr, cc]:
                        met[r, c] = True
    # the candidate groups (8-connected) holding a met cell
    group = np.full((h, w), -1, dtype=np.int64)
    first = np.empty(h * w, dtype=np.int64)  # per group: its smallest flat index
    count = 0
    for r in range(h):
        for c in range(w):
            if not met[r, c] or group[r, c] >= 0:
                continue
            group[r, c] = count
            lowest = r * w + c
            stack[0] = lowest
            top = 1
            while top > 0:
                top -= 1
                f = stack[top]
                if f < lowest:
                    lowest = f
                fr, fc = divmod(f, w)
                for dr in range(-1, 2):
                    for dc in range(-1, 2):
                        rr, cc = fr + dr, fc + dc
                        if 0 <= rr < h and 0 <= cc < w and candidate[rr, cc] and group[rr, cc] < 0:
                            group[rr, cc] = count
                            stack[top] = rr * w + cc
                            top += 1
            first[count] = lowest
            count += 1
    rank = np.empty(count, dtype=np.int64)
    order = np.argsort(first[:count])
    for i in range(count):
        rank[order[i]] = i
    n = 0
    for r in range(h):
        for c in range(w):
            if group[r, c] >= 0:
                n += 1
    rows = np.empty(n, dtype=np.int64)
    cols = np.empty(n, dtype=np.int64)
    ids = np.empty(n, dtype=np.int64)
    k = 0
    for r in range(h):
        for c in range(w):
            g = group[r, c]
            if g >= 0:
                rows[k], cols[k], ids[k] = r, c, rank[g]
                k += 1
    return rows, cols, ids
