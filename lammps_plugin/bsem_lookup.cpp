#include "bsem_lookup.h"

#include "fix_bsem_shape.h"
#include "pair_bsem.h"

#include "error.h"
#include "fix.h"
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
  auto add = [&out](const std::string &name, const ContactRecordSource *src) {
    if (src) out.push_back({name, &src->contact_records(), (long long) src->records_step()});
  };
  add("pair bsem", dynamic_cast<ContactRecordSource *>(lmp->force->pair_match("bsem", 1)));
  for (const char *style : {"bsem/wall", "bsem/bar"})
    for (Fix *f : lmp->modify->get_fix_by_style(std::string("^") + style + "$"))
      add(std::string("fix ") + f->id + " " + style, dynamic_cast<ContactRecordSource *>(f));
  return out;
}

/* ---------------------------------------------------------------------- */

std::vector<BsemWallInfo> LAMMPS_NS::bsem_walls(LAMMPS *lmp, const std::string &caller)
{
  std::vector<BsemWallInfo> out;
  for (const char *style : {"^bsem/wall$", "^bsem/bar$"})
    for (Fix *f : lmp->modify->get_fix_by_style(style)) {
      auto *src = dynamic_cast<ContactRecordSource *>(f);
      if (src) src->append_lines(out);
    }
  std::sort(out.begin(), out.end(),
            [](const BsemWallInfo &a, const BsemWallInfo &b) { return a.partner > b.partner; });
  for (size_t k = 1; k < out.size(); k++)
    if (out[k].partner == out[k - 1].partner)
      lmp->error->all(FLERR, "{}: wall {} is defined by both fix {} and fix {}", caller,
                      out[k].name, out[k - 1].fix_id, out[k].fix_id);
  return out;
}
