#include "bsem_lookup.h"

#include "fix_bsem_bar.h"
#include "fix_bsem_shape.h"
#include "fix_bsem_wall.h"
#include "pair_bsem.h"

#include "error.h"
#include "force.h"
#include "lammps.h"
#include "modify.h"
#include "update.h"

#include <algorithm>

using namespace LAMMPS_NS;

/* ---------------------------------------------------------------------- */

FixBsemShape *LAMMPS_NS::bsem_shape_fix(LAMMPS *lmp, const std::string &caller)
{
  auto fixes = lmp->modify->get_fix_by_style("^bsem/shape$");
  if (fixes.empty())
    lmp->error->all(FLERR, "{} requires fix bsem/shape (the particle shapes): define it first",
                    caller);
  if (fixes.size() > 1)
    lmp->error->all(FLERR, "{}: more than one fix bsem/shape is defined", caller);
  return dynamic_cast<FixBsemShape *>(fixes.front());
}

/* ---------------------------------------------------------------------- */

PairBsem *LAMMPS_NS::bsem_pair(LAMMPS *lmp, const std::string &caller)
{
  auto *pair = dynamic_cast<PairBsem *>(lmp->force->pair_match("bsem", 1));
  if (!pair)
    lmp->error->all(FLERR, "{} requires pair_style bsem (its contact law): define it first",
                    caller);
  return pair;
}

/* ---------------------------------------------------------------------- */

const ContactLaw &LAMMPS_NS::bsem_contact_law(LAMMPS *lmp, const std::string &caller)
{
  return bsem_pair(lmp, caller)->law();
}

/* ---------------------------------------------------------------------- */

std::vector<BsemRecordSource> LAMMPS_NS::bsem_record_sources(LAMMPS *lmp)
{
  std::vector<BsemRecordSource> out;
  auto *pair = dynamic_cast<PairBsem *>(lmp->force->pair_match("bsem", 1));
  if (pair)
    out.push_back({"pair bsem", &pair->contact_records(), (long long) pair->records_step()});
  for (Fix *f : lmp->modify->get_fix_by_style("^bsem/wall$")) {
    auto *w = dynamic_cast<FixBsemWall *>(f);
    out.push_back({std::string("fix ") + f->id + " bsem/wall", &w->contact_records(),
                   (long long) w->records_step()});
  }
  for (Fix *f : lmp->modify->get_fix_by_style("^bsem/bar$")) {
    auto *b = dynamic_cast<FixBsemBar *>(f);
    out.push_back({std::string("fix ") + f->id + " bsem/bar", &b->contact_records(),
                   (long long) b->records_step()});
  }
  return out;
}

/* ---------------------------------------------------------------------- */

std::vector<BsemWallInfo> LAMMPS_NS::bsem_walls(LAMMPS *lmp, const std::string &caller)
{
  std::vector<BsemWallInfo> out;
  for (Fix *f : lmp->modify->get_fix_by_style("^bsem/wall$"))
    for (const BsemLine &l : dynamic_cast<FixBsemWall *>(f)->lines())
      out.push_back({-l.wall_id, bsem_wall_name(l.wall_id), l.position, f->id});
  for (Fix *f : lmp->modify->get_fix_by_style("^bsem/bar$"))
    out.push_back({-BSEM_BAR, "bar", dynamic_cast<FixBsemBar *>(f)->position(), f->id});
  std::sort(out.begin(), out.end(),
            [](const BsemWallInfo &a, const BsemWallInfo &b) { return a.partner > b.partner; });
  for (size_t k = 1; k < out.size(); k++)
    if (out[k].partner == out[k - 1].partner)
      lmp->error->all(FLERR, "{}: wall {} is defined by both fix {} and fix {}", caller,
                      out[k].name, out[k - 1].fix_id, out[k].fix_id);
  return out;
}
