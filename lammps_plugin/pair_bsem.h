/* pair_style bsem kn KN kt KT mu MU [damp_normal ZETA] [dt_safety S]
   pair_coeff * *

   Particle-particle contacts of pybsem spheropolygons and disks (docs/contact-model.md
   2, 3, 6; docs/commands/pair_bsem.md). Half neighbour list, size-based cutoff,
   newton off. */
#ifdef PAIR_CLASS
// clang-format off
PairStyle(bsem,PairBsem);
// clang-format on
#else
#ifndef BSEM_PAIR_BSEM_H
#define BSEM_PAIR_BSEM_H

#include "pair.h"

#include "contact_geometry.h"
#include "contact_law.h"
#include "contact_record_source.h"
#include "history_store.h"
#include "shape_library.h"

#include <vector>

namespace LAMMPS_NS {

class ContactHistory;
class FixBsemShape;
class PairHistory;

class PairBsem : public Pair, public ContactRecordSource, public HistoryStore {
 public:
  PairBsem(class LAMMPS *);
  ~PairBsem() override;
  void compute(int, int) override;
  void settings(int, char **) override;
  void coeff(int, char **) override;
  void init_style() override;
  double init_one(int, int) override;
  void setup() override;
  void finish() override;    // end of a run: the report of extreme overlaps
  void write_restart(FILE *) override;
  void read_restart(FILE *) override;
  void write_restart_settings(FILE *) override;
  void read_restart_settings(FILE *) override;
  double memory_usage() override;
  // HistoryStore: the per-neighbour history into the per-atom slots (pair_history.h)
  void to_slots() override;

  // this style's contact law (the walls and the bar may use it)
  const ContactLaw &law() const { return claw; }
  double dt_safety() const { return safety; }
  // ContactRecordSource: the contacts of the last force evaluation and its timestep
  const std::vector<ContactRecord> &contact_records() const override { return records; }
  bigint records_step() const override { return records_at; }
  // a hash of this rank's particles (ids, x, y, theta) at that evaluation, and now: they
  // differ when the particles were moved, added or removed since (displace_atoms, set, ...)
  unsigned long long records_state() const { return records_hash; }
  unsigned long long state_hash() const;
  FixBsemShape *shape_fix() const { return fshape; }
  // over the current run: contacts with delta > min(a1, a2) (this rank), largest delta/a
  bigint extreme_count() const { return n_extreme; }
  double extreme_ratio() const { return worst_ratio; }

 protected:
  ContactLaw claw;
  double safety;
  FixBsemShape *fshape;
  ContactHistory *history;    // the per-atom slots: the state at run boundaries
  PairHistory *pages;         // the history per neighbour-list entry during a run
  std::vector<ContactRecord> records;
  ContactRecordDemand demand;    // which evaluations keep records

  // global cores of the polygons for the current evaluation, in a direct-mapped cache of
  // `nslot` blocks (atom i in slot i mod nslot, tagged with the evaluation and i): with
  // spatially sorted atoms a core is rotated once per evaluation and stays in the nearest
  // caches between its pairs, instead of a block per atom streamed through memory; nslot
  // is the smallest power of two above the span of the cores' use (build_vertex_cache()). A block
  // holds x[m], y[m], ex[m], ey[m] (m = nvertex rounded up to even; contact_geometry.h's
  // Core); `scratch` serves a pair whose two atoms share a slot
  std::vector<double> cblock, scratch;
  double *cbase = nullptr;    // the first block in cblock, on a 64-byte boundary
  std::vector<unsigned long long> ckey;
  int nslot = 0, blocksize = 0;
  int span = -1;    // core_span() at the last list build
  // the largest distance in storage order over which a core is in use (list pairs)
  int core_span() const;
  unsigned long long generation = 0;
  std::vector<std::vector<double>> shape_den;    // per shape: |edge|^2, local frame, m entries
  std::vector<double> shape_rc;                  // per shape: core circumradius

  bigint n_extreme;
  double worst_ratio;
  bigint records_at;
  unsigned long long records_hash;

  void allocate();
  // collective: warns (rank 0) with the run's count and largest delta/a, then resets
  void report_extremes();
  void build_vertex_cache();
  // atom i's global core (a disk: its centre x[i]), rotated into its slot unless it is there
  // from this evaluation; into `scratch` when its slot is `busy` (the pair's other atom's)
  inline bsem::Core core_of(int i, const BsemShape &s, int shape_index, int busy, int &slot);
  void check_time_step();
};

}    // namespace LAMMPS_NS

#endif
#endif
