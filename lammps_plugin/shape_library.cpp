/* Shape templates: parser, validation, centroid, area and moment of inertia
   (docs/shape-format.md, docs/contact-model.md section 1). */
#include "shape_library.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <cstddef>
#include <fstream>
#include <map>
#include <sstream>

namespace {

const double PI = 3.14159265358979323846;

std::string fmtg(double v)
{
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

// file:line: prefix
std::string where(const std::string &path, int line)
{
  std::string w = path.empty() ? std::string("<shape file>") : path;
  if (line > 0) w += ":" + std::to_string(line);
  return w + ": ";
}

[[noreturn]] void fail(const std::string &path, int line, const std::string &msg)
{
  throw BsemShapeError(where(path, line) + msg);
}

double to_number(const std::string &tok, const std::string &path, int line, const char *what)
{
  const char *s = tok.c_str();
  char *end = nullptr;
  errno = 0;
  double v = std::strtod(s, &end);
  if (end == s || *end != '\0' || errno == ERANGE || !std::isfinite(v))
    fail(path, line, std::string("expected a number for ") + what + ", got '" + tok + "'");
  return v;
}

int to_int(const std::string &tok, const std::string &path, int line, const char *what)
{
  const char *s = tok.c_str();
  char *end = nullptr;
  errno = 0;
  long v = std::strtol(s, &end, 10);
  if (end == s || *end != '\0' || errno == ERANGE || v > 100000000L || v < -100000000L)
    fail(path, line, std::string("expected an integer for ") + what + ", got '" + tok + "'");
  return (int) v;
}

bool valid_name(const std::string &s)
{
  if (s.empty()) return false;
  for (char c : s)
    if (!(std::isalnum((unsigned char) c) || c == '_' || c == '-')) return false;
  return true;
}

std::string join(const std::vector<std::string> &t)
{
  std::string s;
  for (size_t k = 0; k < t.size(); k++) s += (k ? " " : "") + t[k];
  return s;
}

// throws BsemShapeError (message without location) for an invalid core
void check_core(const std::vector<double> &x, const std::vector<double> &y, double a)
{
  const int n = (int) x.size();
  if (n < 1) throw BsemShapeError("a shape needs at least 1 vertex");
  for (int k = 0; k < n; k++)
    if (!std::isfinite(x[k]) || !std::isfinite(y[k]))
      throw BsemShapeError("vertex coordinates must be finite");
  if (!(std::isfinite(a) && a > 0.0))
    throw BsemShapeError("sphero_radius must be > 0, got " + fmtg(a));
  if (n == 2) {
    if (x[0] == x[1] && y[0] == y[1])
      throw BsemShapeError("degenerate two-vertex shape: the vertices coincide");
    return;
  }
  if (n < 3) return;
  double area2 = 0.0;
  for (int k = 0; k < n; k++) {
    const int k1 = (k + 1) % n;
    area2 += x[k] * y[k1] - x[k1] * y[k];
  }
  const double area = 0.5 * area2;
  if (area < 0.0)
    throw BsemShapeError("core polygon is clockwise (signed area " + fmtg(area) +
                         "): list the vertices counter-clockwise");
  double lmax = 0.0;
  for (int k = 0; k < n; k++) {
    const int k1 = (k + 1) % n;
    lmax = std::max(lmax, std::hypot(x[k1] - x[k], y[k1] - y[k]));
  }
  const double tol = BSEM_CONVEX_TOL * lmax * lmax;
  if (lmax == 0.0 || area <= tol)
    throw BsemShapeError("degenerate core polygon (signed area " + fmtg(area) + ")");
  for (int k = 0; k < n; k++) {
    const int k1 = (k + 1) % n, k2 = (k + 2) % n;
    const double ex = x[k1] - x[k], ey = y[k1] - y[k];
    const double fx = x[k2] - x[k1], fy = y[k2] - y[k1];
    const double cross = ex * fy - ey * fx;
    if (cross <= tol)
      throw BsemShapeError("core polygon is not strictly convex at vertex " + std::to_string(k1) +
                           " (" + fmtg(x[k1]) + " " + fmtg(y[k1]) + "): cross product " +
                           fmtg(cross));
  }
}

struct Pending {
  std::string name;
  int line = 0;
  bool has_radius = false;
  double radius = 0.0;
  int nvert = -1;
  int vert_line = 0;
  std::vector<double> x, y;
};

}    // namespace

void spheropolygon_properties(const std::vector<double> &x, const std::vector<double> &y, double a,
                              double &area, double &cx, double &cy, double &polar_centroid)
{
  const int n = (int) x.size();
  double A = 0.0, Sx = 0.0, Sy = 0.0, J = 0.0;    // area, first moments, polar moment (origin)
  if (n == 1) {
    A = PI * a * a;
    Sx = A * x[0];
    Sy = A * y[0];
    J = A * (x[0] * x[0] + y[0] * y[0]) + 0.5 * PI * a * a * a * a;
  } else {
    if (n >= 3) {    // core polygon, triangle fan about the origin
      double c2 = 0.0, sx = 0.0, sy = 0.0, jxx = 0.0, jyy = 0.0;
      for (int k = 0; k < n; k++) {
        const int k1 = (k + 1) % n;
        const double x0 = x[k], y0 = y[k], x1 = x[k1], y1 = y[k1];
        const double c = x0 * y1 - x1 * y0;
        c2 += c;
        sx += (x0 + x1) * c;
        sy += (y0 + y1) * c;
        jyy += (y0 * y0 + y0 * y1 + y1 * y1) * c;
        jxx += (x0 * x0 + x0 * x1 + x1 * x1) * c;
      }
      A += 0.5 * c2;
      Sx += sx / 6.0;
      Sy += sy / 6.0;
      J += (jxx + jyy) / 12.0;
    }
    std::vector<double> nx(n), ny(n), len(n);
    for (int e = 0; e < n; e++) {
      const int e1 = (e + 1) % n;
      const double dx = x[e1] - x[e], dy = y[e1] - y[e];
      len[e] = std::hypot(dx, dy);
      nx[e] = dy / len[e];    // outward normal of a CCW polygon (right of the edge)
      ny[e] = -dx / len[e];
    }
    for (int e = 0; e < n; e++) {    // one rectangle L_e x a outside each edge
      const int e1 = (e + 1) % n;
      const double L = len[e], ra = L * a;
      const double mx = 0.5 * (x[e] + x[e1]) + 0.5 * a * nx[e];
      const double my = 0.5 * (y[e] + y[e1]) + 0.5 * a * ny[e];
      A += ra;
      Sx += ra * mx;
      Sy += ra * my;
      J += ra * (mx * mx + my * my) + ra * (L * L + a * a) / 12.0;
    }
    for (int k = 0; k < n; k++) {    // one sector per vertex, opening = exterior angle
      const int kin = (k - 1 + n) % n;
      double phi;
      if (n == 2)
        phi = PI;
      else
        phi = std::atan2(nx[kin] * ny[k] - ny[kin] * nx[k], nx[kin] * nx[k] + ny[kin] * ny[k]);
      if (phi <= 0.0) continue;
      const double half = 0.5 * phi;
      const double ca = std::cos(half), sa = std::sin(half);
      const double bx = ca * nx[kin] - sa * ny[kin], by = sa * nx[kin] + ca * ny[kin];
      const double sarea = 0.5 * a * a * phi;
      const double r = 2.0 * a * std::sin(half) / (3.0 * half);    // apex to sector centroid
      const double rcx = r * bx, rcy = r * by;
      A += sarea;
      Sx += sarea * (x[k] + rcx);
      Sy += sarea * (y[k] + rcy);
      J += sarea * (x[k] * x[k] + y[k] * y[k]) + 2.0 * sarea * (x[k] * rcx + y[k] * rcy) +
          0.25 * phi * a * a * a * a;
    }
  }
  area = A;
  cx = Sx / A;
  cy = Sy / A;
  polar_centroid = J - A * (cx * cx + cy * cy);
}

BsemShape make_shape(const std::string &name, const std::vector<double> &x,
                     const std::vector<double> &y, double a, const std::string &where_,
                     bool centre)
{
  if (x.size() != y.size()) throw BsemShapeError(where_ + "x and y vertex counts differ");
  try {
    check_core(x, y, a);
  } catch (BsemShapeError &e) {
    throw BsemShapeError(where_ + "shape '" + name + "': " + e.what());
  }
  double area, cx, cy, polar;
  spheropolygon_properties(x, y, a, area, cx, cy, polar);
  if (!centre) cx = cy = 0.0;
  BsemShape s;
  s.name = name;
  s.nvertex = (int) x.size();
  s.sphero_radius = a;
  s.x.resize(s.nvertex);
  s.y.resize(s.nvertex);
  for (int k = 0; k < s.nvertex; k++) {
    s.x[k] = x[k] - cx;
    s.y[k] = y[k] - cy;
  }
  if (s.nvertex == 1) {    // exactly at the origin, I = m R^2 / 2
    s.x[0] = 0.0;
    s.y[0] = 0.0;
    s.area = PI * a * a;
    s.inertia_per_mass = 0.5 * a * a;
  } else {
    // recompute about the new origin (the centroid up to rounding)
    double area2, cx2, cy2, polar2;
    spheropolygon_properties(s.x, s.y, a, area2, cx2, cy2, polar2);
    s.area = area2;
    s.inertia_per_mass = polar2 / area2;
  }
  double rmax = 0.0;
  for (int k = 0; k < s.nvertex; k++) rmax = std::max(rmax, std::hypot(s.x[k], s.y[k]));
  s.bounding_radius = rmax + a;
  return s;
}

std::vector<BsemShape> parse_shape_text(const std::string &text, const std::string &path)
{
  std::vector<std::pair<int, std::vector<std::string>>> lines;
  {
    std::istringstream is(text);
    std::string raw;
    int no = 0;
    while (std::getline(is, raw)) {
      no++;
      auto h = raw.find('#');
      if (h != std::string::npos) raw.erase(h);
      std::istringstream ls(raw);
      std::vector<std::string> toks;
      std::string t;
      while (ls >> t) toks.push_back(t);
      if (!toks.empty()) lines.emplace_back(no, toks);
    }
  }
  if (lines.empty()) fail(path, 0, "empty shape file: 'version 1' missing");
  {
    const auto &l = lines[0];
    if (l.second[0] != "version")
      fail(path, l.first, "the first line must be 'version 1', got '" + join(l.second) + "'");
    if (l.second.size() != 2) fail(path, l.first, "expected 'version 1', got '" + join(l.second) + "'");
    int v = to_int(l.second[1], path, l.first, "version");
    if (v != 1) fail(path, l.first, "unsupported shape file version " + l.second[1]);
  }

  std::vector<BsemShape> shapes;
  std::map<std::string, int> seen;
  Pending cur;
  bool have = false;

  auto finish = [&](int end_line) {
    if (!have) return;
    if (!cur.has_radius) fail(path, cur.line, "shape '" + cur.name + "': no 'sphero_radius' line");
    if (cur.nvert < 0) fail(path, cur.line, "shape '" + cur.name + "': no 'vertices' line");
    if ((int) cur.x.size() != cur.nvert)
      fail(path, end_line,
           "shape '" + cur.name + "': 'vertices " + std::to_string(cur.nvert) + "' (line " +
               std::to_string(cur.vert_line) + ") but " + std::to_string(cur.x.size()) +
               " vertex lines follow");
    shapes.push_back(make_shape(cur.name, cur.x, cur.y, cur.radius, where(path, cur.line)));
  };

  const int last_line = lines.back().first;
  for (size_t li = 1; li < lines.size(); li++) {
    const int no = lines[li].first;
    const auto &toks = lines[li].second;
    const std::string &key = toks[0];
    if (have && cur.nvert >= 0 && (int) cur.x.size() < cur.nvert) {
      if (key == "shape" || key == "sphero_radius" || key == "vertices" || key == "version")
        fail(path, no,
             "shape '" + cur.name + "': 'vertices " + std::to_string(cur.nvert) + "' (line " +
                 std::to_string(cur.vert_line) + ") but only " + std::to_string(cur.x.size()) +
                 " vertex lines before '" + key + "'");
      if (toks.size() != 2) fail(path, no, "a vertex line must be 'x y', got '" + join(toks) + "'");
      cur.x.push_back(to_number(toks[0], path, no, "vertex x"));
      cur.y.push_back(to_number(toks[1], path, no, "vertex y"));
      continue;
    }
    if (key == "shape") {
      finish(no);
      if (toks.size() != 2) fail(path, no, "expected 'shape NAME', got '" + join(toks) + "'");
      const std::string &name = toks[1];
      if (!valid_name(name))
        fail(path, no, "invalid shape name '" + name + "' (allowed: [A-Za-z0-9_-]+)");
      if (seen.count(name))
        fail(path, no,
             "duplicate shape name '" + name + "' (first at line " + std::to_string(seen[name]) + ")");
      seen[name] = no;
      cur = Pending();
      cur.name = name;
      cur.line = no;
      have = true;
    } else if (key == "sphero_radius") {
      if (!have) fail(path, no, "'sphero_radius' before any 'shape NAME'");
      if (cur.has_radius) fail(path, no, "shape '" + cur.name + "': second 'sphero_radius'");
      if (cur.nvert >= 0)
        fail(path, no, "shape '" + cur.name + "': 'sphero_radius' must come before 'vertices'");
      if (toks.size() != 2) fail(path, no, "expected 'sphero_radius A', got '" + join(toks) + "'");
      double r = to_number(toks[1], path, no, "sphero_radius");
      if (!(r > 0.0))
        fail(path, no, "shape '" + cur.name + "': sphero_radius must be > 0, got " + toks[1]);
      cur.radius = r;
      cur.has_radius = true;
    } else if (key == "vertices") {
      if (!have) fail(path, no, "'vertices' before any 'shape NAME'");
      if (!cur.has_radius) fail(path, no, "shape '" + cur.name + "': 'vertices' before 'sphero_radius'");
      if (cur.nvert >= 0) fail(path, no, "shape '" + cur.name + "': second 'vertices' line");
      if (toks.size() != 2) fail(path, no, "expected 'vertices N', got '" + join(toks) + "'");
      int nv = to_int(toks[1], path, no, "vertex count");
      if (nv < 1)
        fail(path, no, "shape '" + cur.name + "': vertex count must be >= 1, got " + toks[1]);
      cur.nvert = nv;
      cur.vert_line = no;
    } else if (key == "version") {
      fail(path, no, "a second 'version' line");
    } else {
      if (have && cur.nvert >= 0 && toks.size() == 2) {
        char *e0 = nullptr, *e1 = nullptr;
        std::strtod(toks[0].c_str(), &e0);
        std::strtod(toks[1].c_str(), &e1);
        if (e0 != toks[0].c_str() && *e0 == '\0' && e1 != toks[1].c_str() && *e1 == '\0')
          fail(path, no,
               "shape '" + cur.name + "': more vertex lines than 'vertices " +
                   std::to_string(cur.nvert) + "' (line " + std::to_string(cur.vert_line) + ")");
      }
      fail(path, no, "unknown keyword '" + key + "'");
    }
  }
  finish(last_line + 1);
  if (shapes.empty()) fail(path, 0, "no shapes in the file");
  return shapes;
}

std::vector<BsemShape> read_shape_file(const std::string &path)
{
  std::ifstream in(path, std::ios::binary);
  if (!in) throw BsemShapeError(where(path, 0) + "cannot open the shape file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_shape_text(ss.str(), path);
}

bool bsem_valid_shape_name(const std::string &name)
{
  return valid_name(name);
}

namespace {
template <class T> void put(std::vector<char> &buf, const T &v)
{
  const char *c = reinterpret_cast<const char *>(&v);
  buf.insert(buf.end(), c, c + sizeof(T));
}

template <class T> T take(const char *&p, const char *end)
{
  if (end - p < (std::ptrdiff_t) sizeof(T)) throw BsemShapeError("truncated shape record");
  T v;
  std::memcpy(&v, p, sizeof(T));
  p += sizeof(T);
  return v;
}
}    // namespace

// record: int name length, name bytes, double density, double a, int n, n x, n y
void pack_shape(const BsemShape &s, std::vector<char> &buf)
{
  put(buf, (int) s.name.size());
  buf.insert(buf.end(), s.name.begin(), s.name.end());
  put(buf, s.density);
  put(buf, s.sphero_radius);
  put(buf, s.nvertex);
  for (int k = 0; k < s.nvertex; k++) put(buf, s.x[k]);
  for (int k = 0; k < s.nvertex; k++) put(buf, s.y[k]);
}

BsemShape unpack_shape(const char *&p, const char *end)
{
  const int len = take<int>(p, end);
  if (len < 1 || len > end - p) throw BsemShapeError("corrupt shape record (name length)");
  const std::string name(p, p + len);
  p += len;
  const double density = take<double>(p, end);
  const double a = take<double>(p, end);
  const int n = take<int>(p, end);
  if (n < 1 || (std::ptrdiff_t) n * 16 > end - p)
    throw BsemShapeError("corrupt shape record (vertex count)");
  std::vector<double> x(n), y(n);
  for (int k = 0; k < n; k++) x[k] = take<double>(p, end);
  for (int k = 0; k < n; k++) y[k] = take<double>(p, end);
  BsemShape s = make_shape(name, x, y, a, "restart: ", false);
  s.density = density;
  return s;
}
