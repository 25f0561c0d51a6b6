/* fix bsem/shape: shape templates, per-atom shape index and orientation, mass, radius
   (docs/commands/fix_bsem_shape.md). */
#include "fix_bsem_shape.h"

#include "contact_history.h"
#include "history_store.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "group.h"
#include "modify.h"
#include "pair.h"
#include "utils.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

using namespace LAMMPS_NS;
using namespace FixConst;

namespace {
const char *const SHAPE_NAME = "shape";             // i_shape
const char *const THETA_NAME = "theta";             // d_theta
}    // namespace

FixBsemShape::FixBsemShape(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), rho(0.0), thick(1.0), nslots(ContactHistory::DEFAULT_SLOTS), a_min(0.0),
    m_min(0.0), rb_max(0.0), w_min(0.0), nfile(0), ishape(-1), itheta(-1), ihist(-1)
{
  if (narg < 5) utils::missing_cmd_args(FLERR, "fix bsem/shape", error);
  if (igroup != 0)
    error->all(FLERR, "Fix bsem/shape must use group all: every atom is a pybsem particle");
  path = arg[3];
  bool have_density = false;
  int iarg = 4;
  while (iarg < narg) {
    const std::string key = arg[iarg];
    if (iarg + 1 >= narg)
      error->all(FLERR, "Fix bsem/shape: keyword {} needs a value", key);
    if (key == "density") {
      rho = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      if (!(rho > 0.0)) error->all(FLERR, "Fix bsem/shape: density must be > 0, got {}", arg[iarg + 1]);
      have_density = true;
    } else if (key == "thickness") {
      thick = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      if (!(thick > 0.0))
        error->all(FLERR, "Fix bsem/shape: thickness must be > 0, got {}", arg[iarg + 1]);
    } else if (key == "history_slots") {
      nslots = utils::inumeric(FLERR, arg[iarg + 1], false, lmp);
      if (nslots < 1 || nslots > 100000)
        error->all(FLERR, "Fix bsem/shape: history_slots must be in 1..100000, got {}", arg[iarg + 1]);
    } else {
      error->all(FLERR, "Fix bsem/shape: unknown keyword {} (known: density thickness history_slots)", key);
    }
    iarg += 2;
  }
  if (!have_density) error->all(FLERR, "Fix bsem/shape: the keyword density RHO is required");
  if (!atom->radius_flag || !atom->rmass_flag || !atom->omega_flag || !atom->torque_flag)
    error->all(FLERR, "Fix bsem/shape requires atom_style sphere (radius, rmass, omega, torque)");
  if (domain->dimension != 2) error->all(FLERR, "Fix bsem/shape requires dimension 2");

  try {
    shapes = read_shape_file(path);
  } catch (std::exception &e) {
    error->all(FLERR, "Fix bsem/shape: {}", e.what());
  }
  nfile = (int) shapes.size();

  a_min = std::numeric_limits<double>::max();
  w_min = std::numeric_limits<double>::max();
  rb_max = 0.0;
  for (const auto &s : shapes) {
    a_min = std::min(a_min, s.sphero_radius);
    w_min = std::min(w_min, bsem_shape_width(s));
    rb_max = std::max(rb_max, s.bounding_radius);
  }

  comm_forward = 1;
  restart_global = 1;    // history_slots, the shape count, the added shapes
  scalar_flag = 1;       // the number of shapes
  global_freq = 1;
  extscalar = 0;
  id_props = std::string(id) + "_PROPS";
  id_hist = std::string(id) + "_HIST";
}

FixBsemShape::~FixBsemShape()
{
  // the property/atom fixes stay: their data belong to the atoms (restart, read_data)
}

void FixBsemShape::post_constructor()
{
  int flag, cols;
  const int is = atom->find_custom(SHAPE_NAME, flag, cols);
  const int it = atom->find_custom(THETA_NAME, flag, cols);
  if (is < 0 && it < 0) {
    if (!modify->get_fix_by_id(id_props))
      modify->add_fix(id_props + " all property/atom i_" + SHAPE_NAME + " d_" + THETA_NAME + " ghost yes");
  } else if (is < 0 || it < 0) {
    error->all(FLERR, "Fix bsem/shape: only one of i_shape and d_theta exists; define both "
                      "(or neither, then this fix creates them)");
  }
  const int ih = atom->find_custom(ContactHistory::NAME, flag, cols);
  if (ih < 0) {
    if (!modify->get_fix_by_id(id_hist))
      modify->add_fix(fmt::format("{} all property/atom d2_{} {}", id_hist, ContactHistory::NAME,
                                  nslots * ContactHistory::NVALUE));
  }
  find_indices();
}

/* global restart state, version 2: doubles {2, history_slots, file shapes, added shapes,
   bytes of the records}, then one pack_shape record per added shape (version 1 had the
   first three doubles) */
void FixBsemShape::write_restart(FILE *fp)
{
  if (comm->me != 0) return;
  std::vector<char> rec;
  for (size_t k = nfile; k < shapes.size(); k++) pack_shape(shapes[k], rec);
  const double head[5] = {2.0, (double) nslots, (double) nfile, (double) (shapes.size() - nfile),
                          (double) rec.size()};
  const int size = (int) (sizeof(head) + rec.size());
  fwrite(&size, sizeof(int), 1, fp);
  fwrite(head, sizeof(double), 5, fp);
  if (!rec.empty()) fwrite(rec.data(), 1, rec.size(), fp);
}

void FixBsemShape::restart(char *buf)
{
  const auto *list = (const double *) buf;
  const int version = (int) list[0];
  const int stored_slots = (int) list[1], stored_shapes = (int) list[2];
  const int added = version >= 2 ? (int) list[3] : 0;
  if (stored_slots != nslots)
    error->all(FLERR,
               "Fix bsem/shape {}: history_slots {} differs from the restart file's {} (the "
               "per-atom history array keeps its width): use history_slots {}",
               id, nslots, stored_slots, stored_slots);
  if (added > 0 && stored_shapes != nfile)
    error->all(FLERR,
               "Fix bsem/shape {}: {} has {} shapes, the restarted run's file had {} and {} "
               "shapes were added after them: the atoms' i_shape would point to other shapes; "
               "use the same shape file",
               id, path, nfile, stored_shapes, added);
  if (added == 0 && stored_shapes != nfile && comm->me == 0)
    error->warning(FLERR,
                   "Fix bsem/shape {}: {} has {} shapes, the restarted run had {}: the "
                   "particles' i_shape refer to the new file",
                   id, path, nfile, stored_shapes);
  const char *p = buf + 5 * sizeof(double);
  const char *end = p + (version >= 2 ? (std::size_t) list[4] : 0);
  for (int k = 0; k < added; k++) {
    try {
      append_shape(unpack_shape(p, end), "restart file");
    } catch (BsemShapeError &e) {
      error->all(FLERR, "Fix bsem/shape {}: restart file, added shape {}: {}", id, k + 1, e.what());
    }
  }
}

void FixBsemShape::append_shape(const BsemShape &s, const char *what)
{
  for (size_t k = 0; k < shapes.size(); k++)
    if (shapes[k].name == s.name)
      error->all(FLERR, "Fix bsem/shape {}: {}: shape name {} exists already (index {})", id,
                 what, s.name, k + 1);
  shapes.push_back(s);
}

/* fix_modify ID add_shape NAME sphero_radius A [density RHO] vertices N x1 y1 ... xN yN */
int FixBsemShape::modify_param(int narg, char **arg)
{
  if (strcmp(arg[0], "add_shape") != 0) return 0;
  const std::string cmd = fmt::format("fix_modify {} add_shape", id);
  if (narg < 2) error->all(FLERR, "{}: needs NAME sphero_radius A vertices N x1 y1 ...", cmd);
  const std::string name = arg[1];
  if (!bsem_valid_shape_name(name))
    error->all(FLERR, "{}: invalid shape name {} (allowed: [A-Za-z0-9_-]+)", cmd, name);
  double a = -1.0, dens = 0.0;
  std::vector<double> x, y;
  int iarg = 2;
  bool have_vertices = false;
  while (iarg < narg && !have_vertices) {
    const std::string key = arg[iarg];
    if (iarg + 1 >= narg) error->all(FLERR, "{} {}: keyword {} needs a value", cmd, name, key);
    if (key == "sphero_radius") {
      a = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      if (!(a > 0.0)) error->all(FLERR, "{} {}: sphero_radius must be > 0, got {}", cmd, name, arg[iarg + 1]);
      iarg += 2;
    } else if (key == "density") {
      dens = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      if (!(dens > 0.0)) error->all(FLERR, "{} {}: density must be > 0, got {}", cmd, name, arg[iarg + 1]);
      iarg += 2;
    } else if (key == "vertices") {
      const int n = utils::inumeric(FLERR, arg[iarg + 1], false, lmp);
      if (n < 1) error->all(FLERR, "{} {}: vertex count must be >= 1, got {}", cmd, name, n);
      if (iarg + 2 + 2 * n > narg)
        error->all(FLERR, "{} {}: vertices {} needs {} coordinates, got {}", cmd, name, n, 2 * n,
                   narg - iarg - 2);
      for (int k = 0; k < n; k++) {
        x.push_back(utils::numeric(FLERR, arg[iarg + 2 + 2 * k], false, lmp));
        y.push_back(utils::numeric(FLERR, arg[iarg + 3 + 2 * k], false, lmp));
      }
      iarg += 2 + 2 * n;
      have_vertices = true;
    } else {
      error->all(FLERR, "{} {}: unknown keyword {} (known: sphero_radius density vertices, "
                        "vertices last)", cmd, name, key);
    }
  }
  if (!have_vertices) error->all(FLERR, "{} {}: the keyword vertices N x1 y1 ... is required", cmd, name);
  if (a < 0.0) error->all(FLERR, "{} {}: sphero_radius A is required before vertices", cmd, name);
  BsemShape s;
  try {
    s = make_shape(name, x, y, a, cmd + ": ");
  } catch (BsemShapeError &e) {
    error->all(FLERR, "{}", e.what());
  }
  s.density = dens;
  append_shape(s, cmd.c_str());
  if (comm->me == 0)
    utils::logmesg(lmp, "fix bsem/shape {}: shape {} added as index {} (area {:.10g} m^2, "
                        "{} vertices)\n", id, name, shapes.size(), s.area, s.nvertex);
  return iarg;
}

double FixBsemShape::compute_scalar()
{
  return (double) shapes.size();
}

void FixBsemShape::find_indices()
{
  int flag, cols, ghost;
  ishape = atom->find_custom_ghost(SHAPE_NAME, flag, cols, ghost);
  if (ishape < 0 || flag != 0 || cols != 0)
    error->all(FLERR, "Fix bsem/shape: i_shape must be an integer per-atom vector");
  if (!ghost)
    error->all(FLERR, "Fix bsem/shape: i_shape must be communicated to ghost atoms (fix "
                      "property/atom ... ghost yes)");
  itheta = atom->find_custom_ghost(THETA_NAME, flag, cols, ghost);
  if (itheta < 0 || flag != 1 || cols != 0)
    error->all(FLERR, "Fix bsem/shape: d_theta must be a floating-point per-atom vector");
  if (!ghost)
    error->all(FLERR, "Fix bsem/shape: d_theta must be communicated to ghost atoms (fix "
                      "property/atom ... ghost yes)");
  ihist = atom->find_custom(ContactHistory::NAME, flag, cols);
  if (ihist < 0 || flag != 1 || cols != nslots * ContactHistory::NVALUE)
    error->all(FLERR,
               "Fix bsem/shape: d2_bsem_history must be a floating-point per-atom array of {} "
               "columns (history_slots {} x {}), found {}",
               nslots * ContactHistory::NVALUE, nslots, ContactHistory::NVALUE, cols);
}

int FixBsemShape::setmask()
{
  int mask = 0;
  mask |= PRE_FORCE;
  mask |= PRE_EXCHANGE;
  mask |= MIN_PRE_EXCHANGE;
  return mask;
}

/* The slots are the history whenever atoms migrate or a run ends (history_store.h): pair
   bsem writes its per-neighbour history back into them. */
void FixBsemShape::history_to_slots()
{
  if (auto *store = dynamic_cast<HistoryStore *>(force->pair_match("bsem", 1)))
    store->to_slots();
}

void FixBsemShape::setup_pre_exchange()
{
  history_to_slots();
}

void FixBsemShape::pre_exchange()
{
  history_to_slots();
}

void FixBsemShape::min_pre_exchange()
{
  history_to_slots();
}

void FixBsemShape::post_run()
{
  history_to_slots();
}

void FixBsemShape::init()
{
  apply_properties();
}

void FixBsemShape::apply_properties()
{
  find_indices();
  int *sh = atom->ivector[ishape];
  double *rmass = atom->rmass;
  double *radius = atom->radius;
  const int nlocal = atom->nlocal;
  const int ns = nshapes();
  double amin = std::numeric_limits<double>::max(), mmin = std::numeric_limits<double>::max();
  double rbmax = 0.0, wmin = std::numeric_limits<double>::max();
  for (int i = 0; i < nlocal; i++) {
    const int k = sh[i];
    if (k < 1 || k > ns)
      error->one(FLERR,
                 "Atom {} has i_shape {}, but fix bsem/shape {} read {} shape(s) from {} "
                 "(valid: 1..{}); set i_shape for every atom",
                 atom->tag[i], k, id, ns, path, ns);
    const BsemShape &s = shapes[k - 1];
    rmass[i] = density_of(s) * s.area * thick;
    radius[i] = s.bounding_radius;
    amin = std::min(amin, s.sphero_radius);
    wmin = std::min(wmin, bsem_shape_width(s));
    rbmax = std::max(rbmax, s.bounding_radius);
    mmin = std::min(mmin, rmass[i]);
  }
  MPI_Allreduce(&amin, &a_min, 1, MPI_DOUBLE, MPI_MIN, world);
  MPI_Allreduce(&mmin, &m_min, 1, MPI_DOUBLE, MPI_MIN, world);
  MPI_Allreduce(&rbmax, &rb_max, 1, MPI_DOUBLE, MPI_MAX, world);
  MPI_Allreduce(&wmin, &w_min, 1, MPI_DOUBLE, MPI_MIN, world);
  if (atom->natoms == 0) {    // no atoms: the file's extremes
    a_min = std::numeric_limits<double>::max();
    w_min = std::numeric_limits<double>::max();
    for (const auto &s : shapes) {
      a_min = std::min(a_min, s.sphero_radius);
      w_min = std::min(w_min, bsem_shape_width(s));
      rb_max = std::max(rb_max, s.bounding_radius);
    }
    m_min = 0.0;
  }
}

void FixBsemShape::setup_pre_force(int)
{
  comm->forward_comm(this);
}

void FixBsemShape::pre_force(int)
{
  // between list builds fix bsem/nve2d, the only style that changes d_theta during a run,
  // advances the ghosts' theta itself (bit for bit as their owners): no communication here
}

int FixBsemShape::pack_forward_comm(int n, int *list, double *buf, int, int *)
{
  const double *th = atom->dvector[itheta];
  for (int k = 0; k < n; k++) buf[k] = th[list[k]];
  return n;
}

void FixBsemShape::unpack_forward_comm(int n, int first, double *buf)
{
  double *th = atom->dvector[itheta];
  for (int k = 0; k < n; k++) th[first + k] = buf[k];
}

int FixBsemShape::shape_of(int i) const
{
  return atom->ivector[ishape][i];
}

double FixBsemShape::theta(int i) const
{
  return atom->dvector[itheta][i];
}

double FixBsemShape::inertia(int i) const
{
  return atom->rmass[i] * shapes[atom->ivector[ishape][i] - 1].inertia_per_mass;
}

void FixBsemShape::global_vertices(int i, double *xy) const
{
  const BsemShape &s = shapes[atom->ivector[ishape][i] - 1];
  const double th = atom->dvector[itheta][i];
  const double c = std::cos(th), sn = std::sin(th);
  const double x0 = atom->x[i][0], y0 = atom->x[i][1];
  for (int k = 0; k < s.nvertex; k++) {
    xy[2 * k] = x0 + (c * s.x[k] - sn * s.y[k]);
    xy[2 * k + 1] = y0 + (sn * s.x[k] + c * s.y[k]);
  }
}

void FixBsemShape::global_core(int i, double *gx, double *gy) const
{
  const BsemShape &s = shapes[atom->ivector[ishape][i] - 1];
  const double th = atom->dvector[itheta][i];
  const double c = std::cos(th), sn = std::sin(th);
  const double x0 = atom->x[i][0], y0 = atom->x[i][1];
  for (int k = 0; k < s.nvertex; k++) {
    gx[k] = x0 + (c * s.x[k] - sn * s.y[k]);
    gy[k] = y0 + (sn * s.x[k] + c * s.y[k]);
  }
}

int *FixBsemShape::shape_vector() const
{
  return atom->ivector[ishape];
}

double *FixBsemShape::theta_vector() const
{
  return atom->dvector[itheta];
}
