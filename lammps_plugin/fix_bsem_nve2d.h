/* fix ID group bsem/nve2d [damp_local ALPHA] [damp_viscous GAMMA]

   Velocity-Verlet in the x-y plane for pybsem particles (docs/contact-model.md 5): x, y,
   theta (d_theta of fix bsem/shape), vx, vy, omega_z, with Cundall's local damping and a
   viscous drag D(f, v) = f - alpha |f| sign(v) - gamma m v (torque: - gamma I omega), v the
   velocity before each half-kick, applied inside the update (atom->f and atom->torque are
   not changed). vz, omega_x, omega_y are set to zero.
   After the drift, the per-step displacement check of contact-model.md 6: s_max = max_i
   (|v_i| + |omega_i| r_i) dt over all ranks; a warning once per run if 2 s_max > a_min / 2,
   an error if 2 s_max > w_min / 2. On several ranks the reduction (MPI_Iallreduce of a
   (double, int) pair) is started after the drift and completed at the start of
   final_integrate(), so that it overlaps the force computation instead of adding a
   synchronisation; the check, and its message, are those of the same step.
   The second half-kick of a step waits for the next initial_integrate() when nothing reads
   v or omega in between (no output, no end_of_step fix due, not the run's last step), and
   is applied there atom by atom before the first half-kick: the same arithmetic, one pass
   over the per-atom arrays per step fewer. */
#ifdef FIX_CLASS
// clang-format off
FixStyle(bsem/nve2d,FixBsemNVE2D);
// clang-format on
#else
#ifndef BSEM_FIX_BSEM_NVE2D_H
#define BSEM_FIX_BSEM_NVE2D_H

#include "fix.h"

#include <vector>

namespace LAMMPS_NS {

class FixBsemShape;

class FixBsemNVE2D : public Fix {
 public:
  FixBsemNVE2D(class LAMMPS *, int, char **);
  int setmask() override;
  void init() override;
  void initial_integrate(int) override;
  void pre_force(int) override;    // the ghosts' theta, as their owners advanced it
  void final_integrate() override;
  void setup(int) override;
  void post_run() override;    // a deferred half-kick is applied
  void reset_dt() override;
  double damp_local() const { return alpha; }
  double damp_viscous() const { return gamma; }

 protected:
  double alpha, gamma;
  double dtv, dtf;
  FixBsemShape *fshape;
  bool warned;    // the displacement warning of this run was given
  // the displacement check (contact-model.md 6): this rank's largest step and its
  // particle's id, |v|, |omega|, r (taken at the drift: atoms may be reordered before the
  // reduction completes); the reduction in flight on several ranks
  struct DoubleInt {
    double value;
    int rank;
  } disp_in, disp_out;
  double disp_info[4];
  MPI_Request disp_req;
  // the second half-kick of the last step is still to be applied to v and omega
  bool pending = false;
  std::vector<Fix *> readers;    // the other end_of_step fixes (setup())
  bool may_defer() const;
  void complete_kick();
  void start_displacement_check(double smax_local, int imax);
  void finish_displacement_check();
  // DAMPED = false: alpha = gamma = 0, D(f, v) = f (the same arithmetic, no tests per atom)
  template <bool DAMPED>
  void half_kick(double m, double I, double *vi, double *omegai, const double *fi, double tau) const;
  template <bool DAMPED, bool CARRY> void first_half();
  template <bool DAMPED> void second_half();
};

}    // namespace LAMMPS_NS

#endif
#endif
