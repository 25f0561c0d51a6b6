/* Finding the plugin's shared objects from any style: the single fix bsem/shape, the
   pair style bsem and its contact law, and every source of contact records (the pair, each
   fix bsem/wall and fix bsem/bar, seen through contact_record_source.h). Errors name the
   style that asked. */
#ifndef BSEM_LOOKUP_H
#define BSEM_LOOKUP_H

#include "contact_law.h"
#include "contact_record_source.h"

#include <string>
#include <vector>

namespace LAMMPS_NS {

class LAMMPS;
class FixBsemShape;
class PairBsem;

// The one fix bsem/shape (error naming `caller` if there is none or more than one).
FixBsemShape *bsem_shape_fix(LAMMPS *lmp, const std::string &caller);

// pair_style bsem (error naming `caller` if it is not defined).
PairBsem *bsem_pair(LAMMPS *lmp, const std::string &caller);

// The contact law of pair_style bsem (error naming `caller` if it is not defined).
const ContactLaw &bsem_contact_law(LAMMPS *lmp, const std::string &caller);

// One source of contact records: the pair style or one wall/bar fix.
struct BsemRecordSource {
  std::string name;                              // "pair bsem", "fix ID bsem/wall", ...
  const std::vector<ContactRecord> *records;     // records of its last force evaluation
  long long step;                                // step of that evaluation (-1: none yet)
};

// Every source present: the pair style (if bsem), then every bsem/wall and bsem/bar fix.
std::vector<BsemRecordSource> bsem_record_sources(LAMMPS *lmp);

// Every wall and bar of every bsem/wall and bsem/bar fix, sorted by wall id
// (error naming `caller` if two fixes define the same wall).
std::vector<BsemWallInfo> bsem_walls(LAMMPS *lmp, const std::string &caller);

}    // namespace LAMMPS_NS

#endif
