#include "bsem_info.h"

#include "bsem_styles.h"
#include "lammpsplugin_abi.h"

#include "comm.h"
#include "error.h"
#include "lammps.h"
#include "utils.h"

using namespace LAMMPS_NS;

void BsemInfo::command(int narg, char ** /*arg*/)
{
  if (narg != 0) error->all(FLERR, "Illegal bsem_info command: it takes no arguments");
  std::string msg = "pybsem LAMMPS plugin " BSEM_PLUGIN_VERSION " (contact model v2, built for LAMMPS " BSEM_LAMMPS_VERSION
                    ", running LAMMPS " + std::string(lmp->version) + ")\n  styles:";
  for (const auto &s : bsem_registered_styles()) msg += " " + s;
  if (comm->me == 0) utils::logmesg(lmp, msg + "\n");
}
