/* fix bsem/quasistatic: the quasi-static criteria of paper eqs. 30-31 (contact-model.md 7)
   as a global scalar (1 when every particle of the group, and the bar, meets all four) and
   vector (the particles' largest |F|, |tau|, |v|, |omega|, the number of bodies failing, the
   thresholds, the bar's |FY + R| and |v|),
   with an optional contact dump written the first time the criteria hold. */
#ifdef FIX_CLASS
// clang-format off
FixStyle(bsem/quasistatic,FixBsemQuasistatic);
// clang-format on
#else
#ifndef BSEM_FIX_QUASISTATIC_H
#define BSEM_FIX_QUASISTATIC_H

#include "fix.h"

#include <string>

namespace LAMMPS_NS {

struct BsemQuasistaticState {
  double max_force = 0.0, max_torque = 0.0, max_velocity = 0.0, max_omega = 0.0;
  double nfail = 0.0;    // particles failing at least one criterion (a double: summed by MPI)
  double ncount = 0.0;   // bodies tested (particles, and the bar)
  int bar_ok = -1;       // the bar: 1 meets the criteria, 0 fails, -1 not tested
  double bar_force = 0.0, bar_velocity = 0.0;    // the bar's |FY + R| and |v_bar| (if tested)
  int flag = 0;          // 1 when nfail == 0 and there is at least one particle
};

class FixBsemQuasistatic : public Fix {
 public:
  FixBsemQuasistatic(class LAMMPS *, int, char **);
  int setmask() override;
  void init() override;
  void setup(int) override;
  void end_of_step() override;
  double compute_scalar() override;
  double compute_vector(int) override;

  // The state now (evaluated at most once per step; collective: call it on every rank).
  const BsemQuasistaticState &state();
  // The thresholds e_f, e_tau, e_v, e_omega in use (valid after init()).
  const double *thresholds() const { return eps; }

  // The criteria for the atoms of a group, from atom->f, torque, v, omega, and for the bar
  // of fix bsem/bar if there is one and with_bar is set (collective).
  static BsemQuasistaticState evaluate(class LAMMPS *, int groupbit, const double eps[4],
                                       bool with_bar = true);
  // The defaults of contact-model.md 7: e_f = 1e-6 a_min kn, e_tau = (1e-3 a_min)^2 kt,
  // e_v = 1e-4 m/s, e_omega = 1e-4 rad/s (a_min from fix bsem/shape, kn kt from the pair).
  static void default_thresholds(class LAMMPS *, const std::string &caller, double eps[4]);

 private:
  double eps[4];          // thresholds in use
  bool user_eps[4];       // given as keywords (else the defaults, recomputed at init)
  bool with_bar;          // `bar yes|no`: test the bar of fix bsem/bar as one more body
  std::string dumpfile;   // `dump FILE` keyword (empty: none)
  bool dump_written;
  BsemQuasistaticState last;
  long long last_step;    // step of `last` (-1: never)
};

}    // namespace LAMMPS_NS

#endif
#endif
