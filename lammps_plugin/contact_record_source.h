/* What the consumers of contact records (write_contact_dump, compute bsem/contact/local,
   fix bsem/quasistatic's dump) see of a style that keeps them: pair bsem, each fix
   bsem/wall and fix bsem/bar implement this interface, so that the consumers and
   bsem_lookup need not know the styles themselves. */
#ifndef BSEM_CONTACT_RECORD_SOURCE_H
#define BSEM_CONTACT_RECORD_SOURCE_H

#include "contact_record.h"

#include <string>
#include <vector>

namespace LAMMPS_NS {

// One wall or bar for the WALLS section of the contact dump.
struct BsemWallInfo {
  int partner;             // -wall_id (xlo -1, xhi -2, ylo -3, yhi -4, bar -5)
  std::string name;        // xlo, xhi, ylo, yhi, bar
  double position;         // x or y of the line
  std::string fix_id;      // the fix that owns it
};

class ContactRecordSource {
 public:
  // the contacts of the last force evaluation, one per local particle and contact
  virtual const std::vector<ContactRecord> &contact_records() const = 0;
  // the timestep of that evaluation (-1 before the first)
  virtual bigint records_step() const = 0;
  // the lines (walls, the bar) this source defines, appended to `out`
  virtual void append_lines(std::vector<BsemWallInfo> & /*out*/) const {}

 protected:
  ~ContactRecordSource() = default;    // the styles are deleted as styles, never as sources
};

}    // namespace LAMMPS_NS

#endif
