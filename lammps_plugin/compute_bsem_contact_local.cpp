#include "compute_bsem_contact_local.h"

#include "bsem_lookup.h"
#include "contact_record.h"

#include "atom.h"
#include "error.h"
#include "memory.h"
#include "update.h"

#include <unordered_set>
#include <vector>

using namespace LAMMPS_NS;

static constexpr int NCOL = 10;

/* ---------------------------------------------------------------------- */

ComputeBsemContactLocal::ComputeBsemContactLocal(LAMMPS *lmp, int narg, char **arg) :
    Compute(lmp, narg, arg), nmax(0), array(nullptr)
{
  if (narg > 3)
    error->all(FLERR, "Illegal compute bsem/contact/local command: unknown keyword {} (it takes "
                      "no arguments)", arg[3]);
  local_flag = 1;
  timeflag = 1;    // users announce their steps, at which the sources keep records
  size_local_cols = NCOL;
  size_local_rows = 0;
}

/* ---------------------------------------------------------------------- */

ComputeBsemContactLocal::~ComputeBsemContactLocal()
{
  memory->destroy(array);
}

/* ---------------------------------------------------------------------- */

void ComputeBsemContactLocal::init()
{
  bsem_pair(lmp, "compute bsem/contact/local");    // error if pair_style bsem is missing
}

/* ---------------------------------------------------------------------- */

void ComputeBsemContactLocal::compute_local()
{
  invoked_local = update->ntimestep;
  const int *mask = atom->mask;
  std::vector<BsemRecordSource> sources = bsem_record_sources(lmp);
  for (const auto &src : sources)
    if (src.step != update->ntimestep)
      error->all(FLERR,
                 "compute bsem/contact/local: the contact records of {} are from step {}, not "
                 "the current step {}: use the compute from output that announces its steps "
                 "(dump local, thermo, fix ave/*), or evaluate it after a run",
                 src.name, src.step, update->ntimestep);

  // rows of records whose particle is a local atom of the group (records are of local atoms)
  std::unordered_set<tagint> ingroup;
  for (int i = 0; i < atom->nlocal; i++)
    if (mask[i] & groupbit) ingroup.insert(atom->tag[i]);
  int n = 0;
  for (const auto &src : sources)
    for (const ContactRecord &r : *src.records) {
      if (ingroup.count(r.id)) n++;
    }
  if (n > nmax) {
    nmax = n + n / 2 + 16;
    memory->destroy(array);
    memory->create(array, nmax, NCOL, "bsem/contact/local:array");
  }
  array_local = array;
  size_local_rows = n;

  int m = 0;
  for (const auto &src : sources)
    for (const ContactRecord &r : *src.records) {
      if (!ingroup.count(r.id)) continue;
      double *row = array[m++];
      row[0] = (double) r.id;
      row[1] = (double) r.partner;
      row[2] = r.p[0];
      row[3] = r.p[1];
      row[4] = r.f[0];
      row[5] = r.f[1];
      row[6] = (double) r.role;
      row[7] = (double) r.vertex;
      row[8] = (double) r.edge;
      row[9] = r.delta;
    }
}

/* ---------------------------------------------------------------------- */

double ComputeBsemContactLocal::memory_usage()
{
  return (double) nmax * NCOL * sizeof(double);
}
