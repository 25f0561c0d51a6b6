/* compute bsem/contact/local: one row per contact record of the last force evaluation
   (pair bsem, every fix bsem/wall and fix bsem/bar) for `dump local`. Columns: id partner
   px py fx fy role vertex edge delta (role 0 active, 1 passive, 2 disk). The sources keep
   records at the steps its users announce (timeflag: a dump's or thermo's output steps). */
#ifdef COMPUTE_CLASS
// clang-format off
ComputeStyle(bsem/contact/local,ComputeBsemContactLocal);
// clang-format on
#else
#ifndef BSEM_COMPUTE_CONTACT_LOCAL_H
#define BSEM_COMPUTE_CONTACT_LOCAL_H

#include "compute.h"

#include "contact_record_source.h"

namespace LAMMPS_NS {

class ComputeBsemContactLocal : public Compute, public ContactRecordConsumer {
 public:
  ComputeBsemContactLocal(class LAMMPS *, int, char **);
  ~ComputeBsemContactLocal() override;
  void init() override;
  void compute_local() override;
  double memory_usage() override;
  // the steps announced to this compute by its users (dump local, thermo: Compute::addstep)
  bool wants_records(bigint step) override { return matchstep(step) != 0; }

 private:
  int nmax;          // allocated rows
  double **array;    // rows x 10
};

}    // namespace LAMMPS_NS

#endif
#endif
