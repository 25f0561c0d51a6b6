#include "fix_bsem_quasistatic.h"

#include "bsem_lookup.h"
#include "fix_bsem_bar.h"
#include "fix_bsem_shape.h"
#include "write_contact_dump.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "modify.h"
#include "update.h"
#include "utils.h"

#include <algorithm>
#include <cmath>
#include <cstring>

using namespace LAMMPS_NS;
using namespace FixConst;

static const char *const EPS_NAMES[4] = {"force", "torque", "velocity", "omega"};

/* ---------------------------------------------------------------------- */

FixBsemQuasistatic::FixBsemQuasistatic(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), with_bar(true), dump_written(false), last_step(-1)
{
  // fix ID group bsem/quasistatic every N [force EF] [torque ET] [velocity EV] [omega EW]
  //                                       [dump FILE]
  if (narg < 5 || strcmp(arg[3], "every") != 0)
    error->all(FLERR, "Illegal fix bsem/quasistatic command: expected 'fix ID group "
                      "bsem/quasistatic every N [force EF] [torque ET] [velocity EV] "
                      "[omega EW] [bar yes|no] [dump FILE]'");
  nevery = utils::inumeric(FLERR, arg[4], false, lmp);
  if (nevery <= 0)
    error->all(FLERR, "Illegal fix bsem/quasistatic command: every N needs N > 0, got {}",
               arg[4]);

  for (int k = 0; k < 4; k++) {
    eps[k] = 0.0;
    user_eps[k] = false;
  }
  int iarg = 5;
  while (iarg < narg) {
    int k = -1;
    for (int m = 0; m < 4; m++)
      if (strcmp(arg[iarg], EPS_NAMES[m]) == 0) k = m;
    if (k >= 0) {
      if (iarg + 2 > narg)
        error->all(FLERR, "Illegal fix bsem/quasistatic command: keyword {} needs a value",
                   arg[iarg]);
      eps[k] = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      if (eps[k] <= 0.0)
        error->all(FLERR, "Illegal fix bsem/quasistatic command: {} threshold must be > 0, got {}",
                   arg[iarg], arg[iarg + 1]);
      user_eps[k] = true;
      iarg += 2;
    } else if (strcmp(arg[iarg], "bar") == 0) {
      if (iarg + 2 > narg)
        error->all(FLERR, "Illegal fix bsem/quasistatic command: keyword bar needs yes or no");
      with_bar = utils::logical(FLERR, arg[iarg + 1], false, lmp) == 1;
      iarg += 2;
    } else if (strcmp(arg[iarg], "dump") == 0) {
      if (iarg + 2 > narg)
        error->all(FLERR, "Illegal fix bsem/quasistatic command: keyword dump needs a file name");
      dumpfile = arg[iarg + 1];
      iarg += 2;
    } else
      error->all(FLERR, "Illegal fix bsem/quasistatic command: unknown keyword {}", arg[iarg]);
  }

  scalar_flag = 1;
  vector_flag = 1;
  size_vector = 11;
  global_freq = 1;    // evaluated on demand at any step (cached per step)
  extscalar = 0;
  extvector = 0;
}

/* ---------------------------------------------------------------------- */

int FixBsemQuasistatic::setmask()
{
  return END_OF_STEP;
}

/* ---------------------------------------------------------------------- */

void FixBsemQuasistatic::init()
{
  if (!atom->omega_flag || !atom->torque_flag)
    error->all(FLERR, "Fix bsem/quasistatic requires atom_style sphere (omega and torque)");
  double def[4];
  default_thresholds(lmp, "fix bsem/quasistatic", def);
  for (int k = 0; k < 4; k++)
    if (!user_eps[k]) eps[k] = def[k];
  last_step = -1;    // the thresholds or the forces may have changed since the last run
}

/* ---------------------------------------------------------------------- */

void FixBsemQuasistatic::setup(int /*vflag*/)
{
  last_step = -1;
  state();
}

/* ---------------------------------------------------------------------- */

void FixBsemQuasistatic::end_of_step()
{
  last_step = -1;    // the forces of this step are new
  const BsemQuasistaticState &s = state();
  if (s.flag && !dumpfile.empty() && !dump_written) {
    write_bsem_contact_dump(lmp, dumpfile);
    dump_written = true;
  }
}

/* ---------------------------------------------------------------------- */

const BsemQuasistaticState &FixBsemQuasistatic::state()
{
  if (last_step != update->ntimestep) {
    last = evaluate(lmp, groupbit, eps, with_bar);
    last_step = update->ntimestep;
  }
  return last;
}

/* ---------------------------------------------------------------------- */

double FixBsemQuasistatic::compute_scalar()
{
  return state().flag ? 1.0 : 0.0;
}

/* ---------------------------------------------------------------------- */

double FixBsemQuasistatic::compute_vector(int n)
{
  const BsemQuasistaticState &s = state();
  switch (n) {
    case 0: return s.max_force;
    case 1: return s.max_torque;
    case 2: return s.max_velocity;
    case 3: return s.max_omega;
    case 4: return s.nfail;
    case 9: return s.bar_force;
    case 10: return s.bar_velocity;
    default: return eps[n - 5];
  }
}

/* ---------------------------------------------------------------------- */

BsemQuasistaticState FixBsemQuasistatic::evaluate(LAMMPS *lmp, int groupbit, const double e[4],
                                                  bool with_bar)
{
  Atom *atom = lmp->atom;
  const int nlocal = atom->nlocal;
  const int *mask = atom->mask;
  double **f = atom->f;
  double **torque = atom->torque;
  double **v = atom->v;
  double **omega = atom->omega;

  // local maxima and counts, reduced in one call each
  double mx[4] = {0.0, 0.0, 0.0, 0.0};
  double cnt[2] = {0.0, 0.0};
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    const double q[4] = {std::sqrt(f[i][0] * f[i][0] + f[i][1] * f[i][1]), std::fabs(torque[i][2]),
                         std::sqrt(v[i][0] * v[i][0] + v[i][1] * v[i][1]), std::fabs(omega[i][2])};
    bool ok = true;
    for (int k = 0; k < 4; k++) {
      // NaN compares false: a NaN force fails the criteria
      if (!(q[k] <= e[k])) ok = false;
      if (q[k] > mx[k] || std::isnan(q[k])) mx[k] = q[k];
    }
    if (!ok) cnt[0] += 1.0;
    cnt[1] += 1.0;
  }
  double gmx[4], gcnt[2];
  MPI_Allreduce(mx, gmx, 4, MPI_DOUBLE, MPI_MAX, lmp->world);
  MPI_Allreduce(cnt, gcnt, 2, MPI_DOUBLE, MPI_SUM, lmp->world);

  BsemQuasistaticState s;
  s.max_force = gmx[0];
  s.max_torque = gmx[1];
  s.max_velocity = gmx[2];
  s.max_omega = gmx[3];
  s.nfail = gcnt[0];
  s.ncount = gcnt[1];
  // the bar is one more body: its contact and applied force FY + R (not its damping, which
  // vanishes with its velocity) against e_f, its velocity against e_v. So a packing the bar
  // has not reached yet (everything at rest, R = 0) is not quasi-static.
  if (with_bar) {
    auto bars = lmp->modify->get_fix_by_style("^bsem/bar$");
    if (!bars.empty()) {
      auto *bar = dynamic_cast<FixBsemBar *>(bars.front());
      const double fb = std::fabs(bar->applied_force() + bar->reaction_y());
      const double vb = std::fabs(bar->velocity());
      s.bar_ok = (fb <= e[0] && vb <= e[2]) ? 1 : 0;
      s.bar_force = fb;
      s.bar_velocity = vb;
      if (!s.bar_ok) s.nfail += 1.0;
      s.ncount += 1.0;
    }
  }
  s.flag = (s.nfail == 0.0 && gcnt[1] > 0.0) ? 1 : 0;
  return s;
}

/* ---------------------------------------------------------------------- */

void FixBsemQuasistatic::default_thresholds(LAMMPS *lmp, const std::string &caller, double e[4])
{
  FixBsemShape *shape = bsem_shape_fix(lmp, caller);
  const ContactLaw &law = bsem_contact_law(lmp, caller);
  const double amin = shape->min_sphero_radius();
  e[0] = 1.0e-6 * amin * law.kn;
  e[1] = (1.0e-3 * amin) * (1.0e-3 * amin) * law.kt;
  e[2] = 1.0e-4;
  e[3] = 1.0e-4;
}
