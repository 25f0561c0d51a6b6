/* Vertex-on-core geometry of docs/contact-model.md section 2 (version 2): the closest
   feature of a vertex on a convex core, the contact normal and point, and which vertices of
   a pair are tested. Header-only, no LAMMPS types.

   A core (struct Core) is given by its global vertex coordinates x[k], y[k], k = 0..n-1,
   counter-clockwise, and its edge vectors ex[k] = x[k+1 mod n] - x[k], ey[k] likewise
   (the same subtraction as in the projection, so the same bits); a disk's core is its single
   vertex (its centre; ex, ey unused). For the masks below (SSE2 when available) a polygon's
   arrays hold an even number of entries, the last one of an odd n a copy of vertex 0 with a
   zero edge vector, and den[k] >= 0 a core's |edge k|^2 in any frame (zero past n): it only
   enters the separating-edge prefilter, whose margin covers its rounding. */
#ifndef BSEM_CONTACT_GEOMETRY_H
#define BSEM_CONTACT_GEOMETRY_H

#include <algorithm>
#include <cmath>
#include <vector>

#ifdef __SSE2__
#include <emmintrin.h>
#endif

namespace bsem {

struct Core {
  const double *x, *y;      // vertex coordinates (global frame)
  const double *ex, *ey;    // edge vectors (polygons)
  const double *den;        // |edge|^2 (polygons; prefilter only)
  int n;                    // number of vertices
};

/* The closest point of a core boundary to a point X. */
struct CoreFeature {
  int edge;       // the edge giving the closest point (-1 for a disk core)
  int vertex;     // the feature vertex (t = 0: edge's start, t = 1: its end), or -1
  double Y[2];    // the closest point
  double d;       // |X - Y|
  bool inside;    // X strictly inside the core polygon (n >= 3 only)
};

/* The clamped projection of X on edge e = (A, B) = (vertex e, vertex e + 1 mod n): Y, its
   squared distance d2 and the feature vertex (e: t <= 0, e + 1 mod n: t >= 1, else -1).
   t = num / den, the division only for an interior point: with den > 0 and correctly
   rounded division, num <= 0 gives t <= 0 and num >= den gives t >= 1, so the branches are
   those of the plain t = num / den test. */
inline double edge_projection(const double X[2], const Core &c, int e, double Y[2], int &vert)
{
  const int e1 = (e + 1 == c.n) ? 0 : e + 1;
  const double ax = c.x[e], ay = c.y[e];
  const double abx = c.ex[e], aby = c.ey[e];
  const double wx = X[0] - ax, wy = X[1] - ay;
  const double num = wx * abx + wy * aby, den = abx * abx + aby * aby;
  double t = 0.0;
  if (num > 0.0 && num < den) t = num / den;
  if (num <= 0.0 || (num < den && t <= 0.0)) {
    Y[0] = ax;
    Y[1] = ay;
    vert = e;
  } else if (num >= den || t >= 1.0) {
    Y[0] = c.x[e1];
    Y[1] = c.y[e1];
    vert = e1;
  } else {
    Y[0] = ax + t * abx;
    Y[1] = ay + t * aby;
    vert = -1;
  }
  const double dx = Y[0] - X[0], dy = Y[1] - X[1];
  return dx * dx + dy * dy;
}

/* cross(B - A, X - A) of edge e: < 0 when X is on the edge's outer side (the edge faces X) */
inline double edge_cross(const double X[2], const Core &c, int e)
{
  return c.ex[e] * (X[1] - c.y[e]) - c.ey[e] * (X[0] - c.x[e]);
}

/* contact-model.md 2, step 1, over every edge: the clamped projection, the smallest
   distance (compared as dx*dx + dy*dy; ties: the lower edge index); Y_e = A exactly when
   t <= 0, B when t >= 1. A two-vertex core (a segment, edges 0->1 and 1->0 on the same
   line) is projected on edge 0 only, and an interior closest point is edge 0 when X is on
   edge 0's outer side (cross(B - A, X - A) < 0), else edge 1: the edge that faces X (the
   literal two-edge minimum would be decided by rounding). For a core of n >= 3 vertices
   the rule of step 1 takes only the edges that face X (closest_feature_facing) when there
   are any; this is the rule over every edge, used when none does (X inside or on the
   core: the error state). */
inline void closest_feature(const double X[2], const Core &c, CoreFeature &f)
{
  const int n = c.n;
  f.inside = false;
  if (n == 1) {
    f.edge = -1;
    f.vertex = 0;
    f.Y[0] = c.x[0];
    f.Y[1] = c.y[0];
    const double dx = f.Y[0] - X[0], dy = f.Y[1] - X[1];
    f.d = std::sqrt(dx * dx + dy * dy);
    return;
  }
  const int ne = (n >= 3) ? n : 1;
  bool all_left = (n >= 3);
  double best = 0.0, best_cross = 0.0;
  f.edge = -1;
  f.vertex = -1;
  for (int e = 0; e < ne; e++) {
    const double cross = edge_cross(X, c, e);
    if (!(cross > 0.0)) all_left = false;
    double Y[2];
    int vert;
    const double d2 = edge_projection(X, c, e, Y, vert);
    if (f.edge < 0 || d2 < best) {
      best = d2;
      best_cross = cross;
      f.edge = e;
      f.vertex = vert;
      f.Y[0] = Y[0];
      f.Y[1] = Y[1];
    }
  }
  if (n == 2 && f.vertex < 0 && !(best_cross < 0.0)) f.edge = 1;
  f.d = std::sqrt(best);
  f.inside = all_left;
}

/* contact-model.md 2, step 1, for a core of n >= 3 vertices and a vertex X that some edge
   faces (cross(B - A, X - A) < 0): the minimum of closest_feature() taken over the facing
   edges only (same projection, same comparison, ties: the lower edge index). `facing`
   holds bit e for each facing edge e < 64; with `far`, the edges from 64 on are tested
   again here (cross < 0). X is outside the core then (f.inside = false). The closest point
   of a convex core to an outside point lies on an edge that faces it, so this differs from
   the minimum over every edge only by rounding-level ties; the reference DEM takes the same
   minimum (pybsem/dem/geometry.py). */
inline void closest_feature_facing(const double X[2], const Core &c, unsigned long long facing,
                                   bool far, CoreFeature &f)
{
  f.inside = false;
  f.edge = -1;
  f.vertex = -1;
  f.Y[0] = f.Y[1] = 0.0;
  double best = 0.0;
  auto candidate = [&](int e) {
    double Y[2];
    int vert;
    const double d2 = edge_projection(X, c, e, Y, vert);
    if (f.edge < 0 || d2 < best) {
      best = d2;
      f.edge = e;
      f.vertex = vert;
      f.Y[0] = Y[0];
      f.Y[1] = Y[1];
    }
  };
  while (facing) {
    const int e = __builtin_ctzll(facing);
    facing &= facing - 1;
    candidate(e);
  }
  if (far)
    for (int e = 64; e < c.n; e++)
      if (edge_cross(X, c, e) < 0.0) candidate(e);
  f.d = std::sqrt(best);
}

/* Bit k (k < count <= 64) set when vertex base + k of core c is within reach of s:
   !(|X - s|^2 > reach2), the reach test's complement (a NaN passes, as before). */
inline unsigned long long reach_bits(const Core &c, int base, int count, const double s[2],
                                     double reach2)
{
  unsigned long long bits = 0;
  int k = 0;
#ifdef __SSE2__
  if (c.n >= 2) {    // the arrays of a polygon hold an even number of entries
    const __m128d sx = _mm_set1_pd(s[0]), sy = _mm_set1_pd(s[1]), r2 = _mm_set1_pd(reach2);
    for (; k < count; k += 2) {    // past count: the padding or the next chunk, masked
      const __m128d gx = _mm_sub_pd(_mm_loadu_pd(c.x + base + k), sx);
      const __m128d gy = _mm_sub_pd(_mm_loadu_pd(c.y + base + k), sy);
      const __m128d d2 = _mm_add_pd(_mm_mul_pd(gx, gx), _mm_mul_pd(gy, gy));
      bits |= (unsigned long long) _mm_movemask_pd(_mm_cmpngt_pd(d2, r2)) << k;
    }
  }
#endif
  for (; k < count; k++) {
    const double gx = c.x[base + k] - s[0], gy = c.y[base + k] - s[1];
    if (!(gx * gx + gy * gy > reach2)) bits |= 1ULL << k;
  }
  return count >= 64 ? bits : bits & ((1ULL << count) - 1);
}

/* The separating-edge test and the facing edges of X against a core of 3..64 vertices:
   returns false when an edge line has X on its outer side farther than r (cross < 0 and
   cross^2 > r2 |edge|^2: no contact, and X is not inside the core); else true with bit e of
   `facing` set for each edge e with cross < 0 (the same cross as edge_cross()). */
inline bool edge_bits(const double X[2], const Core &c, double r2, unsigned long long &facing)
{
  const int n = c.n;
  unsigned long long neg = 0, sep = 0;
#ifdef __SSE2__
  const __m128d X0 = _mm_set1_pd(X[0]), X1 = _mm_set1_pd(X[1]), R2 = _mm_set1_pd(r2);
  const __m128d zero = _mm_setzero_pd();
  for (int e = 0; e < n; e += 2) {
    const __m128d ax = _mm_loadu_pd(c.x + e), ay = _mm_loadu_pd(c.y + e);
    const __m128d abx = _mm_loadu_pd(c.ex + e), aby = _mm_loadu_pd(c.ey + e);
    const __m128d cross =
        _mm_sub_pd(_mm_mul_pd(abx, _mm_sub_pd(X1, ay)), _mm_mul_pd(aby, _mm_sub_pd(X0, ax)));
    const __m128d below = _mm_cmplt_pd(cross, zero);
    const __m128d far =
        _mm_cmpgt_pd(_mm_mul_pd(cross, cross), _mm_mul_pd(R2, _mm_loadu_pd(c.den + e)));
    neg |= (unsigned long long) _mm_movemask_pd(below) << e;
    sep |= (unsigned long long) _mm_movemask_pd(_mm_and_pd(below, far)) << e;
  }
#else
  for (int e = 0; e < n; e++) {
    const double cross = edge_cross(X, c, e);
    if (cross < 0.0) {
      neg |= 1ULL << e;
      if (cross * cross > r2 * c.den[e]) sep |= 1ULL << e;
    }
  }
#endif
  const unsigned long long all = (n >= 64) ? ~0ULL : (1ULL << n) - 1;
  facing = neg & all;
  return !(sep & all);
}

/* contact-model.md 2, steps 2-3, for a vertex X (sphero-radius a1) whose closest point on
   the other core (sphero-radius a2) is Y at distance d > 0:
   delta = a1 + a2 - d, u = (Y - X)/d, N = -u, p = X + (a1 - delta/2) u. */
inline void contact_frame(const double X[2], const double Y[2], double d, double a1, double a2,
                          double &delta, double N[2], double p[2])
{
  delta = a1 + a2 - d;
  const double ux = (Y[0] - X[0]) / d, uy = (Y[1] - X[1]) / d;
  N[0] = -ux;
  N[1] = -uy;
  const double s = a1 - 0.5 * delta;
  p[0] = X[0] + s * ux;
  p[1] = X[1] + s * uy;
}

/* One contact between two particles P (lower id) and Q. */
struct PairContact {
  int dir;         // 0: a vertex of P on Q's core (P is the first particle); 1: of Q on P
  int v;           // the first particle's vertex
  int edge;        // the second particle's edge (edge feature) or -1
  int w;           // the second particle's vertex (vertex feature) or -1
  int code;        // history code: v (contact-model.md 2)
  double delta;    // overlap
  double d;        // |X - Y|
  double N[2];     // unit normal, on the first particle
  double p[2];     // contact point
};

/* A vertex strictly inside (or exactly on) the other core: the error state of
   contact-model.md 2.4 and 6. */
struct PairContactError {
  int dir;        // as in PairContact
  int vertex;     // the offending vertex of the first particle
  bool inside;    // strictly inside (true) or exactly on the core boundary (false)
  // two disks with delta > min(R1, R2) (contact-model.md 6): the centre of the smaller
  // disk (equal radii: P's) is inside the other; dir = 0: P's centre inside Q, 1: Q's in P
  bool disk_in_disk = false;
};

/* Every contact between P and Q by the rules of contact-model.md 2 (version 2), in the
   canonical order: direction P -> Q first, vertices in index order. Which vertices are
   tested:
     - two disks: P's centre against Q's (one contact, P -> Q);
     - a disk and a polygon: the disk's centre against the polygon's core only;
     - two polygons: every vertex of each against the other's core, both directions, no
       deduplication (a mutual corner counts twice).
   cb(const PairContact &) is called for each contact. cP: P's global core, sP its
   centroid, rcP = max_v |v| (the core's circumradius about sP), aP its sphero-radius; same
   for Q. Returns true, or false with `err` filled when a tested vertex is strictly inside
   the other's core or on it (d = 0), whether or not it overlaps, or two disks overlap by
   more than the smaller radius (err.disk_in_disk); no callback after that. Two prefilters
   skip only vertices whose overlap is provably negative and that cannot be inside the
   core: |X - s| > (rc + a1 + a2)(1 + 1e-9) (the core lies within rc of its centroid), and
   an edge line with X on its outer side farther than (a1 + a2)(1 + 1e-9) (bench/: ~5 %
   fewer instructions). The edges that face X (cross < 0) are the candidates of its closest
   point (closest_feature_facing). */
template <class CB>
inline bool for_each_pair_contact(const Core &cP, const double sP[2], double rcP, double aP,
                                  const Core &cQ, const double sQ[2], double rcQ, double aQ,
                                  CB &&cb, PairContactError &err)
{
  const int nP = cP.n, nQ = cQ.n;
  // disk-disk: P -> Q only; disk-polygon: only the disk's centre against the polygon
  bool do_dir[2] = {true, true};
  if (nP == 1)
    do_dir[1] = false;
  else if (nQ == 1)
    do_dir[0] = false;

  // two disks: delta > min(R1, R2) is an error (contact-model.md 6)
  const bool disks = (nP == 1 && nQ == 1);
  const double amin = std::min(aP, aQ);
  for (int dir = 0; dir < 2; dir++) {
    if (!do_dir[dir]) continue;
    const Core &c1 = dir ? cQ : cP;
    const Core &c2 = dir ? cP : cQ;
    const int n1 = c1.n, n2 = c2.n;
    const double a1 = dir ? aQ : aP, a2 = dir ? aP : aQ;
    const double *s2 = dir ? sP : sQ;
    const double rc2 = dir ? rcP : rcQ;
    const double reach = (rc2 + a1 + a2) * (1.0 + 1e-9);
    const double reach2 = reach * reach;
    const double r = (a1 + a2) * (1.0 + 1e-9);
    const double r2 = r * r;
    for (int base = 0; base < n1; base += 64) {
      unsigned long long within = reach_bits(c1, base, std::min(64, n1 - base), s2, reach2);
      while (within) {
        const int v = base + __builtin_ctzll(within);
        within &= within - 1;
        const double X[2] = {c1.x[v], c1.y[v]};
        CoreFeature f;
        if (n2 >= 3 && n2 <= 64) {
          unsigned long long facing;
          if (!edge_bits(X, c2, r2, facing)) continue;
          if (facing)
            closest_feature_facing(X, c2, facing, false, f);
          else
            closest_feature(X, c2, f);    // X inside or on the core: the error below
        } else if (n2 > 64) {
          bool sep = false, any = false;
          unsigned long long facing = 0;
          for (int e = 0; e < n2 && !sep; e++) {
            const double cross = edge_cross(X, c2, e);
            if (cross < 0.0) {
              sep = cross * cross > r2 * c2.den[e];
              any = true;
              if (e < 64) facing |= 1ULL << e;
            }
          }
          if (sep) continue;
          if (any)
            closest_feature_facing(X, c2, facing, true, f);
          else
            closest_feature(X, c2, f);
        } else {
          closest_feature(X, c2, f);
        }
        if (f.inside || f.d == 0.0) {
          err.dir = dir;
          err.vertex = v;
          err.inside = f.inside;
          return false;
        }
        if (!(a1 + a2 - f.d > 0.0)) continue;
        if (disks && a1 + a2 - f.d > amin) {
          err.dir = (a2 < a1) ? 1 : 0;    // the smaller disk's centre is inside the other
          err.vertex = 0;
          err.inside = true;
          err.disk_in_disk = true;
          return false;
        }
        PairContact c;
        c.dir = dir;
        c.v = v;
        c.w = (f.vertex >= 0) ? f.vertex : -1;
        c.edge = (f.vertex >= 0) ? -1 : f.edge;
        c.code = v;
        c.d = f.d;
        contact_frame(X, f.Y, f.d, a1, a2, c.delta, c.N, c.p);
        cb(c);
      }
    }
  }
  return true;
}

}    // namespace bsem

#endif
