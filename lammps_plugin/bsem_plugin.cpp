/* Registers every pybsem style with LAMMPS (see lammpsplugin_abi.h). */
#include "lammpsplugin_abi.h"

#include "bsem_info.h"
#include "bsem_styles.h"
#include "fix_bsem_nve2d.h"
#include "fix_bsem_shape.h"
#include "pair_bsem.h"
// walls, bar, criteria, contact output
#include "compute_bsem_contact_local.h"
#include "fix_bsem_bar.h"
#include "fix_bsem_quasistatic.h"
#include "fix_bsem_wall.h"
#include "write_contact_dump.h"

#include "lammps.h"

#include <string>
#include <vector>

using namespace LAMMPS_NS;

namespace {

std::vector<std::string> registered;

template <class T> void *make_command(void *lmp) { return new T(static_cast<LAMMPS *>(lmp)); }
template <class T> void *make_pair(void *lmp) { return new T(static_cast<LAMMPS *>(lmp)); }
template <class T> void *make_fix(void *lmp, int narg, char **arg)
{
  return new T(static_cast<LAMMPS *>(lmp), narg, arg);
}
template <class T> void *make_compute(void *lmp, int narg, char **arg)
{
  return new T(static_cast<LAMMPS *>(lmp), narg, arg);
}

void add(lammpsplugin_regfunc reg, void *lmp, void *handle, const char *style, const char *name,
         const char *info, lammpsplugin_factory1 *v1, lammpsplugin_factory2 *v2)
{
  lammpsplugin_t plugin;
  plugin.version = BSEM_LAMMPS_VERSION;
  plugin.style = style;
  plugin.name = name;
  plugin.info = info;
  plugin.author = "pybsem developers";
  if (v1)
    plugin.creator.v1 = v1;
  else
    plugin.creator.v2 = v2;
  plugin.handle = handle;
  (*reg)(&plugin, lmp);
  registered.push_back(std::string(style) + " " + name);
}

}    // namespace

const std::vector<std::string> &bsem_registered_styles()
{
  return registered;
}

extern "C" void lammpsplugin_init(void *lmp, void *handle, void *regfunc)
{
  auto reg = (lammpsplugin_regfunc) regfunc;
  registered.clear();
  add(reg, lmp, handle, "command", "bsem_info", "pybsem: plugin version and styles",
      &make_command<BsemInfo>, nullptr);
  add(reg, lmp, handle, "fix", "bsem/shape", "pybsem: shape templates and per-atom shape data",
      nullptr, &make_fix<FixBsemShape>);
  add(reg, lmp, handle, "pair", "bsem", "pybsem: spheropolygon contacts", &make_pair<PairBsem>,
      nullptr);
  add(reg, lmp, handle, "fix", "bsem/nve2d", "pybsem: 2D velocity-Verlet with local damping",
      nullptr, &make_fix<FixBsemNVE2D>);
  // walls, bar, criteria, contact output
  add(reg, lmp, handle, "fix", "bsem/wall", "pybsem: rigid walls", nullptr,
      &make_fix<FixBsemWall>);
  add(reg, lmp, handle, "fix", "bsem/bar", "pybsem: force-driven loading bar", nullptr,
      &make_fix<FixBsemBar>);
  add(reg, lmp, handle, "fix", "bsem/quasistatic", "pybsem: quasi-static criteria (eqs. 30-31)",
      nullptr, &make_fix<FixBsemQuasistatic>);
  add(reg, lmp, handle, "compute", "bsem/contact/local", "pybsem: per-contact local data",
      nullptr, &make_compute<ComputeBsemContactLocal>);
  add(reg, lmp, handle, "command", "write_contact_dump", "pybsem: write the contact dump",
      &make_command<WriteContactDump>, nullptr);
}
