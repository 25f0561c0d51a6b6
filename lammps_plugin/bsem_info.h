/* bsem_info command: prints the plugin's version and the styles it registered. */
#ifdef COMMAND_CLASS
// clang-format off
CommandStyle(bsem_info,BsemInfo);
// clang-format on
#else
#ifndef BSEM_INFO_H
#define BSEM_INFO_H

#include "command.h"

namespace LAMMPS_NS {

class BsemInfo : public Command {
 public:
  BsemInfo(class LAMMPS *lmp) : Command(lmp) {}
  void command(int, char **) override;
};

}    // namespace LAMMPS_NS

#endif
#endif
