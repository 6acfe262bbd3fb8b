# Particles as boxes (docs/method.md, "Particles as boxes"): each marker particle stands for an
# axis-aligned box of its material -- centre (x, y), widths (wx, wy) -- holding its volume. The
# sweep cuts boxes at faces by geometry, the merge keeps the moments of the pieces it joins.
# Shared inlines (no Python objects, nogil).
from libc.math cimport sqrt


cdef inline double box_measure(bint radial, double a, double b) noexcept nogil:
    """The volume of [a, b] along a sweep per unit of the other extents: its length, or along
    the radius of an r-z grid (volume per radian) half the difference of the squares."""
    if radial:
        return 0.5 * (b * b - a * a)
    return b - a


cdef inline double box_cut(bint radial, double a, double b, double frac) noexcept nogil:
    """The point c of [a, b] with box_measure(a, c) = frac * box_measure(a, b)."""
    if radial:
        return sqrt(a * a + frac * (b * b - a * a))
    return a + frac * (b - a)


cdef inline double box_area(double v, double yc, bint rz) noexcept nogil:
    """The area of a box of volume v centred at radius yc (r-z: volume = area x radius of the
    centre, exact for a box that does not cross the axis); planar: v."""
    if rz:
        return v / yc if yc > 0.0 else 0.0
    return v
