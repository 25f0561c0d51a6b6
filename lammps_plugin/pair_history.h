/* Tangential history of pair bsem per neighbour-list entry (docs/contact-model.md 2-4), in
   the manner of LAMMPS' fix neigh/history: contiguous in neighbour-list order, so that the
   pair loop reads and writes it sequentially instead of searching per-atom slots.

   Between two list builds entry e (the e-th (i, j) of the list, rows in ilist order) keeps
   the contacts (code = the first particle's vertex v, dir, xi) found at the last evaluation,
   sorted by (dir, code), the canonical order in which the contact search finds them. An
   evaluation reads the contacts of the last one and writes its own into a second buffer
   (contacts not found now are forgotten, as in contact_history.h); end() swaps the two.

   The per-atom slots (contact_history.h) stay the state at every run boundary: the pages
   are filled from them at the first evaluation after a list build or a run boundary
   (from_slots(): each row's atom i holds every contact of its entries, with partner
   tag[j]; the particle slots are then cleared, the walls' and the bar's stay), and written
   back by to_slots() (both local atoms of an entry get the contact; stamp = the step of
   the last evaluation), which fix bsem/shape calls before atoms migrate and at the end of
   every run (history_store.h). */
#ifndef BSEM_PAIR_HISTORY_H
#define BSEM_PAIR_HISTORY_H

#include "pointers.h"

#include <vector>

namespace LAMMPS_NS {

class ContactHistory;
class NeighList;

class PairHistory : protected Pointers {
 public:
  struct Contact {
    double xi;    // tangential displacement (m)
    int code;     // the first particle's vertex
    int dir;      // 0: the lower-id particle is the vertex owner, 1: the higher-id one
    // built in place, field by field (not a temporary copied in as one 16-byte load)
    Contact(double xi_, int code_, int dir_) : xi(xi_), code(code_), dir(dir_) {}
  };

  explicit PairHistory(LAMMPS *lmp) : Pointers(lmp) {}

  bool holds_history() const { return valid; }
  // start of an evaluation on `list`: from_slots() first if the slots hold the history
  void begin(NeighList *list, ContactHistory &slots);
  // entry e's contacts of the last evaluation: [first(e), first(e + 1))
  int first(int e) const { return cur_off[e]; }
  const Contact &old_contact(int k) const { return cur[k]; }
  // entry e starts now (call for every entry, in order, and once more with e = nentry)
  void open(int e) { nxt_off[e] = (int) nxt.size(); }
  void add(double xi, int code, int dir) { nxt.emplace_back(xi, code, dir); }
  // end of the evaluation: this one's contacts become the last ones
  void end();
  // write the contacts into both local atoms' slots (error->one if an atom has no free
  // slot); then the slots hold the history. A no-op when they already do
  void to_slots(NeighList *list, ContactHistory &slots);
  // forget the pages (the slots hold the history, e.g. after the law lost its friction)
  void invalidate() { valid = false; }
  double memory_usage() const;

 private:
  bool valid = false;
  bigint stamp = -1;    // the step of the last evaluation
  int nentry = 0;
  std::vector<Contact> cur, nxt;
  std::vector<int> cur_off, nxt_off;
  void from_slots(NeighList *list, ContactHistory &slots);
};

}    // namespace LAMMPS_NS

#endif
