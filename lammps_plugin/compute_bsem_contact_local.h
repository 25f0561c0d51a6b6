/* compute bsem/contact/local: one row per contact record of the last force evaluation
   (pair bsem, every fix bsem/wall and fix bsem/bar) for `dump local`. Columns: id partner
   px py fx fy role vertex edge delta (role 0 active, 1 passive, 2 disk). */
#ifdef COMPUTE_CLASS
// clang-format off
ComputeStyle(bsem/contact/local,ComputeBsemContactLocal);
// clang-format on
#else
#ifndef BSEM_COMPUTE_CONTACT_LOCAL_H
#define BSEM_COMPUTE_CONTACT_LOCAL_H

#include "compute.h"

namespace LAMMPS_NS {

class ComputeBsemContactLocal : public Compute {
 public:
  ComputeBsemContactLocal(class LAMMPS *, int, char **);
  ~ComputeBsemContactLocal() override;
  void init() override;
  void compute_local() override;
  double memory_usage() override;

 private:
  int nmax;          // allocated rows
  double **array;    // rows x 10
};

}    // namespace LAMMPS_NS

#endif
#endif
