/* Shape templates of pybsem (docs/shape-format.md, docs/contact-model.md section 1).

   No LAMMPS types: this file and shape_library.cpp can be compiled and tested alone.
   Errors are thrown as BsemShapeError whose what() names the file, the line and the shape. */
#ifndef BSEM_SHAPE_LIBRARY_H
#define BSEM_SHAPE_LIBRARY_H

#include <stdexcept>
#include <cmath>
#include <string>
#include <vector>

struct BsemShape {
  std::string name;
  int nvertex = 0;
  std::vector<double> x, y;    // core vertices, local frame, CCW, centred on the spheropolygon centroid
  double sphero_radius = 0.0;      // a (m); a disk has one vertex at the origin and a = R
  double area = 0.0;               // spheropolygon area per unit thickness (m^2)
  double inertia_per_mass = 0.0;   // polar moment about the centroid / mass (m^2)
  double bounding_radius = 0.0;    // max |v| + a (m)
  double density = 0.0;            // own mass density (kg/m^3); 0: the fix's density
  bool is_disk() const { return nvertex == 1; }
  // number of edges: 0 for a disk, nvertex otherwise (a two-vertex shape has 0->1 and 1->0)
  int nedge() const { return nvertex == 1 ? 0 : nvertex; }
};

/* The particle width of contact-model.md 6: w = 2 (c + a), c the distance from the
   centroid (the local origin) to the nearest edge line of the core; c = 0 for a disk and
   a two-vertex shape (so a disk's w = 2R, a rounded segment's 2a). */
inline double bsem_shape_width(const BsemShape &s)
{
  double c = 0.0;
  if (s.nvertex >= 3) {
    c = -1.0;
    for (int e = 0; e < s.nvertex; e++) {
      const int e1 = (e + 1 == s.nvertex) ? 0 : e + 1;
      const double ex = s.x[e1] - s.x[e], ey = s.y[e1] - s.y[e];
      // distance of the origin from the line of edge e (positive inside a CCW core)
      const double dist = (s.x[e] * s.y[e1] - s.y[e] * s.x[e1]) / std::sqrt(ex * ex + ey * ey);
      if (c < 0.0 || dist < c) c = dist;
    }
    if (c < 0.0) c = 0.0;
  }
  return 2.0 * (c + s.sphero_radius);
}

class BsemShapeError : public std::runtime_error {
 public:
  explicit BsemShapeError(const std::string &msg) : std::runtime_error(msg) {}
};

/* Tolerance of the convexity test (contact-model.md 1): a cross product of consecutive
   edges <= BSEM_CONVEX_TOL * L^2 (L = longest core edge) is rejected. */
constexpr double BSEM_CONVEX_TOL = 1e-12;

/* Reads every shape of a shape file, in file order (shape index k is element k-1). */
std::vector<BsemShape> read_shape_file(const std::string &path);

/* Parses shape-file text; `path` is only used in messages. */
std::vector<BsemShape> parse_shape_text(const std::string &text, const std::string &path);

/* Builds a validated, centred shape from raw vertices (throws BsemShapeError with `where`
   prefixed to the message). centre = false keeps the vertices as given (they are centred
   already, e.g. read back from a restart file: the same bits). */
BsemShape make_shape(const std::string &name, const std::vector<double> &x,
                     const std::vector<double> &y, double sphero_radius,
                     const std::string &where = "", bool centre = true);

/* True for a valid shape name ([A-Za-z0-9_-]+, docs/shape-format.md). */
bool bsem_valid_shape_name(const std::string &name);

/* Binary form of a shape (name, density, sphero-radius, vertices) appended to buf, and read
   back from [p, end) (p advanced; BsemShapeError on a truncated or invalid record). */
void pack_shape(const BsemShape &s, std::vector<char> &buf);
BsemShape unpack_shape(const char *&p, const char *end);

/* Exact spheropolygon properties about the given origin (no validation):
   area, centroid (cx, cy) and polar second moment about the centroid, per unit density and thickness. */
void spheropolygon_properties(const std::vector<double> &x, const std::vector<double> &y, double a,
                              double &area, double &cx, double &cy, double &polar_centroid);

#endif
