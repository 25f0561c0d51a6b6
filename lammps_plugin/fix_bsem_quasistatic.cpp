#include "fix_bsem_quasistatic.h"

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
    Fix(lmp, narg, arg), dump_written(false)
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
    user_value[k] = 0.0;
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
      user_value[k] = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      if (user_value[k] <= 0.0)
        error->all(FLERR, "Illegal fix bsem/quasistatic command: {} threshold must be > 0, got {}",
                   arg[iarg], arg[iarg + 1]);
      user_eps[k] = true;
      iarg += 2;
    } else if (strcmp(arg[iarg], "bar") == 0) {
      if (iarg + 2 > narg)
        error->all(FLERR, "Illegal fix bsem/quasistatic command: keyword bar needs yes or no");
      criteria.with_bar = utils::logical(FLERR, arg[iarg + 1], false, lmp) == 1;
      iarg += 2;
    } else if (strcmp(arg[iarg], "dump") == 0) {
      if (iarg + 2 > narg)
        error->all(FLERR, "Illegal fix bsem/quasistatic command: keyword dump needs a file name");
      dumpfile = arg[iarg + 1];
      iarg += 2;
    } else
      error->all(FLERR, "Illegal fix bsem/quasistatic command: unknown keyword {}", arg[iarg]);
  }

  criteria.groupbit = groupbit;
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
  BsemQuasistaticCriteria::default_thresholds(lmp, "fix bsem/quasistatic", def);
  for (int k = 0; k < 4; k++) criteria.eps[k] = user_eps[k] ? user_value[k] : def[k];
  criteria.groupbit = groupbit;
  criteria.invalidate();    // the thresholds or the forces may have changed since the last run
}

/* ---------------------------------------------------------------------- */

void FixBsemQuasistatic::setup(int /*vflag*/)
{
  criteria.invalidate();
  criteria.state(lmp);
}

/* ---------------------------------------------------------------------- */

void FixBsemQuasistatic::end_of_step()
{
  criteria.invalidate();    // the forces of this step are new
  const BsemQuasistaticState &s = criteria.state(lmp);
  if (s.flag && !dumpfile.empty() && !dump_written) {
    write_bsem_contact_dump(lmp, dumpfile);
    dump_written = true;
  }
}

/* ---------------------------------------------------------------------- */

void *FixBsemQuasistatic::extract(const char *name, int &dim)
{
  dim = 0;
  if (strcmp(name, BsemQuasistaticCriteria::EXTRACT_NAME) == 0) return &criteria;
  return nullptr;
}

/* ---------------------------------------------------------------------- */

double FixBsemQuasistatic::compute_scalar()
{
  return criteria.state(lmp).flag ? 1.0 : 0.0;
}

/* ---------------------------------------------------------------------- */

double FixBsemQuasistatic::compute_vector(int n)
{
  const BsemQuasistaticState &s = criteria.state(lmp);
  switch (n) {
    case 0: return s.max_force;
    case 1: return s.max_torque;
    case 2: return s.max_velocity;
    case 3: return s.max_omega;
    case 4: return s.nfail;
    case 9: return s.bar_force;
    case 10: return s.bar_velocity;
    default: return criteria.eps[n - 5];
  }
}
