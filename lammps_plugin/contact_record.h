/* One row of the contact dump's CONTACTS section (docs/dump-format.md), kept by the pair
   style, the walls and the bar for their local atoms after each force evaluation. */
#ifndef BSEM_CONTACT_RECORD_H
#define BSEM_CONTACT_RECORD_H

#include "lmptype.h"

namespace LAMMPS_NS {

enum BsemContactRole { BSEM_ROLE_ACTIVE = 0, BSEM_ROLE_PASSIVE = 1, BSEM_ROLE_DISK = 2 };

struct ContactRecord {
  tagint id;         // the particle this row is for (a local atom)
  tagint partner;    // the other particle's id (> 0) or -wall_id (< 0)
  double p[2];       // contact point, global frame (m)
  double f[2];       // force ON particle `id` (N)
  int role;          // BSEM_ROLE_ACTIVE (its vertex), _PASSIVE (its edge), _DISK
  int vertex, edge;  // vertex index (active/disk, edge = -1) or edge index (passive, vertex = -1)
  double delta;      // overlap (m)
  // not written; the dump's order of rows with equal (id, partner, vertex, edge)
  // (contact-model.md 2): the vertex owner's row first, then by the partner's vertex index
  int owner = 1;     // 1: this row's particle owns the contact's vertex (walls: always)
  int pvertex = -1;  // the partner's vertex index of the contact (owner rows: -1)
};

}    // namespace LAMMPS_NS

#endif
