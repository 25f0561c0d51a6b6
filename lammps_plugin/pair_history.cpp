/* Tangential history of pair bsem per neighbour-list entry (see pair_history.h). */
#include "pair_history.h"

#include "contact_history.h"

#include "atom.h"
#include "error.h"
#include "neigh_list.h"
#include "neighbor.h"
#include "update.h"

#include <algorithm>

using namespace LAMMPS_NS;

namespace {
int count_entries(const NeighList *list)
{
  int n = 0;
  for (int ii = 0; ii < list->inum; ii++) n += list->numneigh[list->ilist[ii]];
  return n;
}
}    // namespace

void PairHistory::from_slots(NeighList *list, ContactHistory &slots)
{
  slots.refresh();
  const tagint *tag = atom->tag;
  const int nlocal = atom->nlocal;
  constexpr int NV = ContactHistory::NVALUE;
  nentry = count_entries(list);
  cur.clear();
  cur_off.assign(nentry + 1, 0);
  nxt_off.assign(nentry + 1, 0);
  int e = 0;
  for (int ii = 0; ii < list->inum; ii++) {
    const int i = list->ilist[ii];
    const int *jlist = list->firstneigh[i];
    const int jnum = list->numneigh[i];
    const double *row = slots.slots(i);
    const int used = (i < nlocal) ? slots.count(i) : 0;
    for (int jj = 0; jj < jnum; jj++, e++) {
      const int j = jlist[jj] & NEIGHMASK;
      const double partner = (double) tag[j];
      const size_t start = cur.size();
      cur_off[e] = (int) start;
      for (int k = 0; k < used; k++) {
        const double *s = row + NV * k;
        if (s[0] == partner) cur.emplace_back(s[3], (int) s[1], (int) s[2]);
      }
      std::sort(cur.begin() + start, cur.end(), [](const Contact &a, const Contact &b) {
        return a.dir != b.dir ? a.dir < b.dir : a.code < b.code;
      });
    }
  }
  cur_off[nentry] = (int) cur.size();
  // the pages hold the particle contacts now; the slots keep the walls' and the bar's
  for (int i = 0; i < nlocal; i++) slots.clear_owner(i, 1.0);
  valid = true;
}

void PairHistory::begin(NeighList *list, ContactHistory &slots)
{
  if (!valid) from_slots(list, slots);
  nxt.clear();
  nxt_off.resize(nentry + 1);
}

void PairHistory::end()
{
  cur.swap(nxt);
  cur_off.swap(nxt_off);
  stamp = update->ntimestep;
}

void PairHistory::to_slots(NeighList *list, ContactHistory &slots)
{
  if (!valid) return;
  valid = false;
  if (count_entries(list) != nentry)
    error->one(FLERR, "pair bsem: the neighbour list changed without its history being stored "
                      "(internal error)");
  slots.refresh();
  const tagint *tag = atom->tag;
  const int nlocal = atom->nlocal;
  const double st = (double) stamp;
  int e = 0;
  for (int ii = 0; ii < list->inum; ii++) {
    const int i = list->ilist[ii];
    const int *jlist = list->firstneigh[i];
    const int jnum = list->numneigh[i];
    for (int jj = 0; jj < jnum; jj++, e++) {
      const int j = jlist[jj] & NEIGHMASK;
      for (int k = cur_off[e]; k < cur_off[e + 1]; k++) {
        const Contact &c = cur[k];
        if (i < nlocal) slots.append(i, (double) tag[j], c.code, c.dir, c.xi, st);
        if (j < nlocal) slots.append(j, (double) tag[i], c.code, c.dir, c.xi, st);
      }
    }
  }
}

double PairHistory::memory_usage() const
{
  return (double) (cur.capacity() + nxt.capacity()) * sizeof(Contact) +
      (double) (cur_off.capacity() + nxt_off.capacity()) * sizeof(int);
}
