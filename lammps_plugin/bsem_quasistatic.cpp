/* The quasi-static criteria (see bsem_quasistatic.h). */
#include "bsem_quasistatic.h"

#include "bsem_lookup.h"
#include "fix_bsem_bar.h"
#include "fix_bsem_shape.h"

#include "atom.h"
#include "lammps.h"
#include "modify.h"
#include "update.h"

#include <cmath>

using namespace LAMMPS_NS;

/* ---------------------------------------------------------------------- */

const BsemQuasistaticState &BsemQuasistaticCriteria::state(LAMMPS *lmp)
{
  if (last_step != lmp->update->ntimestep) {
    last = evaluate(lmp, groupbit, eps, with_bar);
    last_step = lmp->update->ntimestep;
  }
  return last;
}

/* ---------------------------------------------------------------------- */

BsemQuasistaticState BsemQuasistaticCriteria::evaluate(LAMMPS *lmp, int groupbit,
                                                       const double e[4], bool with_bar)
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

void BsemQuasistaticCriteria::default_thresholds(LAMMPS *lmp, const std::string &caller,
                                                 double e[4])
{
  FixBsemShape *shape = bsem_shape_fix(lmp, caller);
  const ContactLaw &law = bsem_contact_law(lmp, caller);
  const double amin = shape->min_sphero_radius();
  e[0] = 1.0e-6 * amin * law.kn;
  e[1] = (1.0e-3 * amin) * (1.0e-3 * amin) * law.kt;
  e[2] = 1.0e-4;
  e[3] = 1.0e-4;
}
