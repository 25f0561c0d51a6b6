/* Contact records between the styles that keep them and those that read them.

   Sources (pair bsem, each fix bsem/wall and fix bsem/bar) implement ContactRecordSource,
   so that the consumers (write_contact_dump, compute bsem/contact/local, fix
   bsem/quasistatic's dump) and bsem_lookup need not know the styles themselves.

   A source keeps the records of a force evaluation only when one is read (they cost a few
   per cent of a step otherwise): at the setup of every run, rerun or minimisation (run 0,
   the start of a run), at every step of a minimisation, at the last step of a run (for
   write_contact_dump after it), and at the steps a ContactRecordConsumer (compute
   bsem/contact/local, fix bsem/quasistatic at the steps it tests) asks for. records_step() is the
   step of the last evaluation that kept them; a consumer checks it against the current
   step. */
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

// A fix or compute that reads the records: whether it reads those of the evaluation at
// `step` (called once per step, before the forces, by every source).
class ContactRecordConsumer {
 public:
  virtual bool wants_records(bigint step) = 0;

 protected:
  ~ContactRecordConsumer() = default;
};

// Which force evaluations keep records (see above); one per source.
class ContactRecordDemand {
 public:
  // collect the consumers defined now (call from the source's init)
  void init(class LAMMPS *lmp);
  // whether the force evaluation now keeps records (the answer is cached per step)
  bool wanted(class LAMMPS *lmp);

 private:
  std::vector<ContactRecordConsumer *> consumers;
  bigint step = -1;
  int setup = -1;
  bool answer = true;
};

}    // namespace LAMMPS_NS

#endif
