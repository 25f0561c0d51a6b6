/* Contacts of a particle's vertices (a disk's centre) with a straight line: a rigid wall
   or the loading bar (docs/contact-model.md 4). Shared by fix bsem/wall and fix bsem/bar. */
#ifndef BSEM_LINE_CONTACT_H
#define BSEM_LINE_CONTACT_H

#include "contact_law.h"
#include "contact_record.h"

#include <string>
#include <vector>

namespace LAMMPS_NS {

class LAMMPS;
class ContactHistory;
class FixBsemShape;

// Wall ids of contact-model.md 4 (partner = -id).
enum BsemWallId { BSEM_XLO = 1, BSEM_XHI = 2, BSEM_YLO = 3, BSEM_YHI = 4, BSEM_BAR = 5 };

// A line N . X = offset with unit normal N pointing into the particle side: the signed
// distance of X (> 0 on the particle side) is N . X - offset.
struct BsemLine {
  int wall_id;         // BsemWallId
  double N[2];         // unit normal, into the particle side
  double offset;       // N . (a point of the line)
  double velocity[2];  // the line's velocity (0 for a wall; (0, v_bar) for the bar)
  double position;     // x or y of the line (for messages and dumps)
};

// The line of a wall id at position c (x for xlo/xhi, y for ylo/yhi/bar), at rest.
BsemLine bsem_make_line(int wall_id, double c);
// "xlo", "xhi", "ylo", "yhi", "bar"
const char *bsem_wall_name(int wall_id);

// Counters of overlaps beyond the sphero-radius (contact-model.md 6), this rank.
struct BsemExtreme {
  long long count = 0;
  double worst_ratio = 0.0;    // largest delta / a
};

// The contacts of local atom i with `line`: adds the forces and torques to atom->f and
// atom->torque, appends one record per contact to *records (if not null), adds the sum of the forces on the particle
// to fsum[2]. History (when the law has one): slots (partner -wall_id, code = vertex,
// dir 0); the caller calls hist->end_step(i, -wall_id) after this. xy: the 2*nv global
// core coordinates of atom i. Stops with an error (error->one) if the particle's centre is
// on the wrong side of the line (`who` names the fix).
int bsem_line_contacts(LAMMPS *lmp, const ContactLaw &law, ContactHistory *hist,
                       const BsemLine &line, int i, const double *xy, int nv, double a,
                       bool disk, std::vector<ContactRecord> *records, double fsum[2],
                       BsemExtreme &ext, const std::string &who);

// Error (collective, error->all) if the centre of any local atom of the group is on the
// wrong side of the line (or on it). Call at setup.
void bsem_check_line_side(LAMMPS *lmp, int groupbit, const BsemLine &line, const std::string &who);

// Warns once (rank 0) if overlaps beyond the sphero-radius were seen (summed over ranks).
void bsem_report_extreme(LAMMPS *lmp, const BsemExtreme &ext, const std::string &who);

}    // namespace LAMMPS_NS

#endif
