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

#include "bsem_quasistatic.h"
#include "contact_record_source.h"

#include <string>

namespace LAMMPS_NS {

class FixBsemQuasistatic : public Fix, public ContactRecordConsumer {
 public:
  FixBsemQuasistatic(class LAMMPS *, int, char **);
  int setmask() override;
  void init() override;
  void setup(int) override;
  void end_of_step() override;
  double compute_scalar() override;
  double compute_vector(int) override;

  // "bsem/quasistatic/criteria" (dim 0): this fix's BsemQuasistaticCriteria
  void *extract(const char *, int &) override;
  // the records of every step it tests (every N): for its `dump` keyword, and because a
  // `fix halt` on its value may end the run there, before write_contact_dump
  bool wants_records(bigint step) override { return step % nevery == 0; }

 private:
  BsemQuasistaticCriteria criteria;    // thresholds in use, group, bar yes|no, cached state
  double user_value[4];   // thresholds given as keywords
  bool user_eps[4];       // given as keywords (else the defaults, recomputed at init)
  std::string dumpfile;   // `dump FILE` keyword (empty: none)
  bool dump_written;
};

}    // namespace LAMMPS_NS

#endif
#endif
