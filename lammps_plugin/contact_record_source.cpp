/* Which force evaluations keep contact records (see contact_record_source.h). */
#include "contact_record_source.h"

#include "compute.h"
#include "fix.h"
#include "lammps.h"
#include "modify.h"
#include "update.h"

using namespace LAMMPS_NS;

void ContactRecordDemand::init(LAMMPS *lmp)
{
  consumers.clear();
  for (Fix *f : lmp->modify->get_fix_list())
    if (auto *c = dynamic_cast<ContactRecordConsumer *>(f)) consumers.push_back(c);
  for (Compute *k : lmp->modify->get_compute_list())
    if (auto *c = dynamic_cast<ContactRecordConsumer *>(k)) consumers.push_back(c);
  step = -1;
  setup = -1;
}

bool ContactRecordDemand::wanted(LAMMPS *lmp)
{
  const Update *u = lmp->update;
  if (u->ntimestep == step && u->setupflag == setup) return answer;
  step = u->ntimestep;
  setup = u->setupflag;
  // setup, minimisation (whichflag 2) or no run: always; the last step of a run
  answer = u->setupflag || u->whichflag != 1 || u->ntimestep >= u->laststep;
  // every consumer is asked (a compute's list of steps advances when asked)
  for (ContactRecordConsumer *c : consumers)
    if (c->wants_records(step)) answer = true;
  return answer;
}
