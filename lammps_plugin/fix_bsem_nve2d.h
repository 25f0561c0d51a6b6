/* fix ID group bsem/nve2d [damp_local ALPHA]

   Velocity-Verlet in the x-y plane for pybsem particles (docs/contact-model.md 5): x, y,
   theta (d_theta of fix bsem/shape), vx, vy, omega_z, with Cundall's local damping
   D(f, v) = f - alpha |f| sign(v) applied inside the update (atom->f and atom->torque are
   not changed). vz, omega_x, omega_y are set to zero. */
#ifdef FIX_CLASS
// clang-format off
FixStyle(bsem/nve2d,FixBsemNVE2D);
// clang-format on
#else
#ifndef BSEM_FIX_BSEM_NVE2D_H
#define BSEM_FIX_BSEM_NVE2D_H

#include "fix.h"

namespace LAMMPS_NS {

class FixBsemShape;

class FixBsemNVE2D : public Fix {
 public:
  FixBsemNVE2D(class LAMMPS *, int, char **);
  int setmask() override;
  void init() override;
  void initial_integrate(int) override;
  void final_integrate() override;
  void reset_dt() override;
  double damp_local() const { return alpha; }

 protected:
  double alpha;
  double dtv, dtf;
  FixBsemShape *fshape;
};

}    // namespace LAMMPS_NS

#endif
#endif
