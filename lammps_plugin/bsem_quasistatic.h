/* The quasi-static criteria of paper eqs. 30-31 (docs/contact-model.md 7): the thresholds,
   their evaluation over the atoms of a group (and the bar of fix bsem/bar), and the state
   cached per step. fix bsem/quasistatic keeps one BsemQuasistaticCriteria (reachable
   through its extract("bsem/quasistatic/criteria")); write_contact_dump evaluates the
   same criteria, with that fix's settings when there is one. */
#ifndef BSEM_QUASISTATIC_H
#define BSEM_QUASISTATIC_H

#include <string>

namespace LAMMPS_NS {

class LAMMPS;

struct BsemQuasistaticState {
  double max_force = 0.0, max_torque = 0.0, max_velocity = 0.0, max_omega = 0.0;
  double nfail = 0.0;    // particles failing at least one criterion (a double: summed by MPI)
  double ncount = 0.0;   // bodies tested (particles, and the bar)
  int bar_ok = -1;       // the bar: 1 meets the criteria, 0 fails, -1 not tested
  double bar_force = 0.0, bar_velocity = 0.0;    // the bar's |FY + R| and |v_bar| (if tested)
  int flag = 0;          // 1 when nfail == 0 and there is at least one particle
};

class BsemQuasistaticCriteria {
 public:
  static constexpr const char *EXTRACT_NAME = "bsem/quasistatic/criteria";

  double eps[4] = {0.0, 0.0, 0.0, 0.0};    // e_f, e_tau, e_v, e_omega in use
  int groupbit = 1;                         // the atoms tested (1: group all)
  bool with_bar = true;                     // test the bar of fix bsem/bar as one more body

  // The state now, evaluated at most once per step (collective: call it on every rank).
  const BsemQuasistaticState &state(LAMMPS *lmp);
  // Forget the cached state (new forces at the same step, new thresholds).
  void invalidate() { last_step = -1; }

  // The criteria for the atoms of a group, from atom->f, torque, v, omega, and for the bar
  // of fix bsem/bar if there is one and with_bar is set (collective).
  static BsemQuasistaticState evaluate(LAMMPS *lmp, int groupbit, const double eps[4],
                                       bool with_bar = true);
  // The defaults of contact-model.md 7: e_f = 1e-6 a_min kn, e_tau = (1e-3 a_min)^2 kt,
  // e_v = 1e-4 m/s, e_omega = 1e-4 rad/s (a_min from fix bsem/shape, kn kt from the pair).
  static void default_thresholds(LAMMPS *lmp, const std::string &caller, double eps[4]);

 private:
  BsemQuasistaticState last;
  long long last_step = -1;    // step of `last` (-1: none)
};

}    // namespace LAMMPS_NS

#endif
