/* write_contact_dump FILE: the contact dump of docs/dump-format.md (version 1) from the last
   force evaluation. write_bsem_contact_dump() is the one writer, also used by
   fix bsem/quasistatic's `dump` keyword. */
#ifdef COMMAND_CLASS
// clang-format off
CommandStyle(write_contact_dump,WriteContactDump);
// clang-format on
#else
#ifndef BSEM_WRITE_CONTACT_DUMP_H
#define BSEM_WRITE_CONTACT_DUMP_H

#include "command.h"

#include <string>

namespace LAMMPS_NS {

class WriteContactDump : public Command {
 public:
  WriteContactDump(class LAMMPS *lmp) : Command(lmp) {}
  void command(int, char **) override;
};

// Writes the contact dump to `file` (a '*' is replaced by the current step): gathers every
// rank's particles and contact records to rank 0, sorts them, writes FILE.tmp and renames it.
// Collective: call it on every rank. Returns the file name written.
std::string write_bsem_contact_dump(class LAMMPS *lmp, const std::string &file);

}    // namespace LAMMPS_NS

#endif
#endif
