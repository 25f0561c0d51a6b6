#include "fix_bsem_bar.h"

#include "bsem_lookup.h"
#include "contact_history.h"
#include "fix_bsem_shape.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "neighbor.h"
#include "update.h"
#include "modify.h"
#include "utils.h"

#include <cmath>
#include <cstring>

using namespace LAMMPS_NS;
using namespace FixConst;

static constexpr int RESTART_VERSION = 2;
// version, ybar, vbar, reaction x, reaction y, damping force, damping force known (0/1)
static constexpr int RESTART_N = 7;

/* ---------------------------------------------------------------------- */

FixBsemBar::FixBsemBar(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), ybar(0.0), vbar(0.0), fapplied(0.0), mass(0.0), damping(0.0),
    ncontact(0), rec_step(-1), fshape(nullptr), history(nullptr), dtf(0.0), nc_checked(0),
    stability_warned(false), fdamp(0.0), have_fdamp(false)
{
  reaction[0] = reaction[1] = 0.0;
  bool has_y = false, has_force = false, has_mass = false;
  int iarg = 3;
  auto value = [&](const char *kw) {
    if (iarg + 2 > narg)
      error->all(FLERR, "Illegal fix bsem/bar command: keyword {} needs a value", kw);
    return utils::numeric(FLERR, arg[iarg + 1], false, lmp);
  };
  while (iarg < narg) {
    if (strcmp(arg[iarg], "y") == 0) {
      ybar = value("y");
      has_y = true;
    } else if (strcmp(arg[iarg], "force") == 0) {
      fapplied = value("force");
      has_force = true;
    } else if (strcmp(arg[iarg], "mass") == 0) {
      mass = value("mass");
      if (!(mass > 0.0))
        error->all(FLERR, "Illegal fix bsem/bar command: mass must be > 0, got {}", arg[iarg + 1]);
      has_mass = true;
    } else if (strcmp(arg[iarg], "damping") == 0) {
      damping = value("damping");
      if (damping < 0.0)
        error->all(FLERR, "Illegal fix bsem/bar command: damping must be >= 0, got {}",
                   arg[iarg + 1]);
    } else if (strcmp(arg[iarg], "velocity") == 0) {
      vbar = value("velocity");
    } else
      error->all(FLERR, "Illegal fix bsem/bar command: unknown keyword {} (expected y, force, "
                        "mass, damping or velocity)", arg[iarg]);
    iarg += 2;
  }
  if (!has_y || !has_force || !has_mass)
    error->all(FLERR, "Illegal fix bsem/bar command: missing {}: expected 'fix ID group bsem/bar "
                      "y Y0 force FY mass M [damping C] [velocity V0]'",
               !has_y ? "y" : (!has_force ? "force" : "mass"));

  time_integrate = 0;    // it integrates only itself, not the atoms
  restart_global = 1;
  scalar_flag = 1;
  vector_flag = 1;
  size_vector = 6;
  global_freq = 1;
  extscalar = 0;
  extvector = 0;
}

/* ---------------------------------------------------------------------- */

FixBsemBar::~FixBsemBar()
{
  delete history;
}

/* ---------------------------------------------------------------------- */

int FixBsemBar::setmask()
{
  return INITIAL_INTEGRATE | POST_FORCE | FINAL_INTEGRATE;
}

/* ---------------------------------------------------------------------- */

void FixBsemBar::init()
{
  who = fmt::format("fix {} bsem/bar", id);
  if (domain->dimension != 2) error->all(FLERR, "{} requires dimension 2", who);
  if (!(atom->omega_flag && atom->torque_flag && atom->rmass_flag))
    error->all(FLERR, "{} requires atom_style sphere (rmass, omega, torque)", who);
  if (lmp->modify->get_fix_by_style("^bsem/bar$").size() > 1)
    error->all(FLERR, "{}: only one fix bsem/bar is allowed", who);
  law = bsem_contact_law(lmp, who);
  fshape = bsem_shape_fix(lmp, who);
  delete history;
  history = new ContactHistory(lmp);
  bsem_walls(lmp, who);
  dtf = 0.5 * update->dt / mass;
  extreme = BsemExtreme();
  demand.init(lmp);
}

/* ---------------------------------------------------------------------- */

void FixBsemBar::reset_dt()
{
  dtf = 0.5 * update->dt / mass;
}

/* ---------------------------------------------------------------------- */

void FixBsemBar::setup(int vflag)
{
  BsemLine line = bsem_make_line(BSEM_BAR, ybar);
  bsem_check_line_side(lmp, groupbit, line, who);
  // the time-step check: at this setup's contacts, then whenever their number grows
  nc_checked = 0;
  stability_warned = false;
  // a frictionless law keeps no history: drop bar slots left by an earlier law (as pair bsem)
  if (!law.has_history()) {
    history->refresh();
    for (int i = 0; i < atom->nlocal; i++) history->clear_owner(i, -BSEM_BAR);
  }
  post_force(vflag);
}

/* ---------------------------------------------------------------------- */

void FixBsemBar::initial_integrate(int /*vflag*/)
{
  vbar += dtf * total_force();
  ybar += update->dt * vbar;
}

/* ---------------------------------------------------------------------- */

void FixBsemBar::final_integrate()
{
  vbar += dtf * total_force();
}

/* ---------------------------------------------------------------------- */

void FixBsemBar::post_force(int /*vflag*/)
{
  const int nlocal = atom->nlocal;
  const int *mask = atom->mask;
  const bool hist = law.has_history();
  if (hist) history->refresh();

  BsemLine line = bsem_make_line(BSEM_BAR, ybar);
  line.velocity[1] = vbar;

  // contact records only for an evaluation that someone reads (contact_record_source.h)
  const bool keep = demand.wanted(lmp);
  if (keep) {
    records.clear();
    rec_step = update->ntimestep;
  }
  double fsum[2] = {0.0, 0.0};
  int n = 0;
  double sqrt_mass = 0.0;    // sum over the bar's contacts of sqrt(m) of the particle
  // history: compacted only for atoms with a contact now or at the last evaluation (as in
  // fix bsem/wall); every atom at setup and after reneighbouring
  const bool all_atoms = update->setupflag || update->whichflag != 1 || neighbor->ago == 0;
  std::vector<int> previous;
  previous.swap(touched);
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    const BsemShape &sh = fshape->shape(fshape->shape_of(i));
    const double dc = line.N[0] * atom->x[i][0] + line.N[1] * atom->x[i][1] - line.offset;
    const bool near = dc < sh.bounding_radius || !(dc > 0.0);
    if (near) {
      xy.resize(2 * sh.nvertex);
      fshape->global_vertices(i, xy.data());
      const int m = bsem_line_contacts(lmp, law, hist ? history : nullptr, line, i, xy.data(),
                                       sh.nvertex, sh.sphero_radius, sh.is_disk(),
                                       keep ? &records : nullptr, fsum, extreme, who);
      if (m) {
        touched.push_back(i);
        sqrt_mass += m * std::sqrt(atom->rmass[i]);
      }
      n += m;
    }
    if (hist && (near || all_atoms)) history->end_step(i, -BSEM_BAR);
  }
  if (hist && !all_atoms)
    for (int i : previous) history->end_step(i, -BSEM_BAR);    // idempotent
  // the reaction on the bar: minus the sum of its contact forces on the particles
  double local[4] = {-fsum[0], -fsum[1], (double) n, sqrt_mass}, all[4];
  MPI_Allreduce(local, all, 4, MPI_DOUBLE, MPI_SUM, world);
  reaction[0] = all[0];
  reaction[1] = all[1];
  ncontact = (int) all[2];
  if (ncontact > nc_checked) {
    nc_checked = ncontact;
    check_stability(all[3]);
  }
  if (!lmp->update->setupflag || !have_fdamp) {
    fdamp = -damping * vbar;
    have_fdamp = true;
  }
}

/* ----------------------------------------------------------------------
   The bar on its n_c contacts is a mass M on a spring k = n_c kn with a dashpot
   c = C + sum_contacts 2 zeta sqrt(kn m) (m the particle's mass, the contact's meff).
   Velocity-Verlet with the viscous force at the half-step velocity is stable only for
   dt < (2/w)(sqrt(1 + z^2) - z), w = sqrt(k/M), z = c/(2 M w), i.e. for
   M > M_min = dt (k dt + 2 c)/4 (docs/commands/fix_bsem_bar.md). A warning once per run,
   at the setup or at the step the number of contacts grows past the limit. The same on
   every rank (the reduced sums); rank 0 prints.
------------------------------------------------------------------------- */

void FixBsemBar::check_stability(double sqrt_mass_sum)
{
  if (stability_warned || ncontact <= 0) return;
  const double dt = update->dt;
  const double k = ncontact * law.kn;
  const double c = damping + 2.0 * law.damp_normal * std::sqrt(law.kn) * sqrt_mass_sum;
  const double mass_min = 0.25 * dt * (k * dt + 2.0 * c);
  if (mass > mass_min) return;
  const double w = std::sqrt(k / mass);
  const double z = c / (2.0 * mass * w);
  // (2/w)(sqrt(1 + z^2) - z) without the cancellation at large z
  const double dt_limit = 2.0 / (w * (std::sqrt(1.0 + z * z) + z));
  stability_warned = true;
  if (comm->me == 0)
    error->warning(FLERR,
                   "{}: the bar (mass M = {:.6g} kg) on n_c = {} contacts at step {} is unstable "
                   "at dt = {:.6g} s: velocity-Verlet needs dt < (2/w)(sqrt(1+z^2) - z) = {:.6g} "
                   "s, with w = sqrt(n_c kn/M) = {:.6g} 1/s, z = c/(2 M w) = {:.6g}, c = C + "
                   "n_c 2 zeta sqrt(kn m) = {:.6g} N s/m; give the bar a mass above {:.6g} kg or "
                   "reduce the timestep (warned once per run)",
                   who, mass, ncontact, update->ntimestep, dt, dt_limit, w, z, c, mass_min);
}

/* ---------------------------------------------------------------------- */

void FixBsemBar::post_run()
{
  bsem_report_extreme(lmp, extreme, who);
  extreme = BsemExtreme();
}

/* ---------------------------------------------------------------------- */

double FixBsemBar::compute_scalar()
{
  return ybar;
}

void FixBsemBar::append_lines(std::vector<BsemWallInfo> &out) const
{
  out.push_back({-BSEM_BAR, "bar", ybar, id});
}

/* ---------------------------------------------------------------------- */

/* ----------------------------------------------------------------------
   1 y, 2 v, 3 reaction fy (force of the particles on the bar), 4 applied FY,
   5 number of contacts, 6 reaction fx
------------------------------------------------------------------------- */

double FixBsemBar::compute_vector(int n)
{
  switch (n) {
    case 0: return ybar;
    case 1: return vbar;
    case 2: return reaction[1];
    case 3: return fapplied;
    case 4: return (double) ncontact;
    default: return reaction[0];
  }
}

/* ---------------------------------------------------------------------- */

void FixBsemBar::write_restart(FILE *fp)
{
  if (comm->me != 0) return;
  double list[RESTART_N] = {(double) RESTART_VERSION, ybar, vbar, reaction[0], reaction[1],
                            fdamp, have_fdamp ? 1.0 : 0.0};
  int size = RESTART_N * sizeof(double);
  fwrite(&size, sizeof(int), 1, fp);
  fwrite(list, sizeof(double), RESTART_N, fp);
}

/* ---------------------------------------------------------------------- */

void FixBsemBar::restart(char *buf)
{
  const double *list = (const double *) buf;
  if ((int) list[0] != RESTART_VERSION)
    error->all(FLERR, "fix {} bsem/bar: restart file has bar state version {}, expected {}", id,
               (int) list[0], RESTART_VERSION);
  ybar = list[1];
  vbar = list[2];
  reaction[0] = list[3];
  reaction[1] = list[4];
  fdamp = list[5];
  have_fdamp = list[6] != 0.0;
  if (comm->me == 0)
    utils::logmesg(lmp, "fix {} bsem/bar: the bar restored from the restart file: y = {:.17g}, "
                        "v = {:.17g} (the y and velocity keywords are ignored)\n", id, ybar, vbar);
}
