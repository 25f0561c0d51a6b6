/* fix ID group bsem/wall xlo X | xhi X | ylo Y | yhi Y ...

   Rigid, fixed walls for pybsem particles (docs/contact-model.md 4,
   docs/commands/fix_bsem_wall.md): every vertex of a polygon (a disk's centre) against
   each line, with pair bsem's contact law and tangential history. Global vector: the force
   of the particles on each wall (fx, fy per wall, in keyword order). */
#ifdef FIX_CLASS
// clang-format off
FixStyle(bsem/wall,FixBsemWall);
// clang-format on
#else
#ifndef BSEM_FIX_BSEM_WALL_H
#define BSEM_FIX_BSEM_WALL_H

#include "fix.h"

#include "bsem_line_contact.h"
#include "contact_record_source.h"

#include <string>
#include <vector>

namespace LAMMPS_NS {

class ContactHistory;
class FixBsemShape;

class FixBsemWall : public Fix, public ContactRecordSource {
 public:
  FixBsemWall(class LAMMPS *, int, char **);
  ~FixBsemWall() override;
  int setmask() override;
  void init() override;
  void setup(int) override;
  void post_force(int) override;
  void post_run() override;
  double compute_vector(int) override;

  // ContactRecordSource
  const std::vector<ContactRecord> &contact_records() const override { return records; }
  bigint records_step() const override { return rec_step; }    // -1: no evaluation yet
  void append_lines(std::vector<BsemWallInfo> &out) const override;


 private:
  std::vector<BsemLine> walls;
  std::vector<ContactRecord> records;
  bigint rec_step;
  ContactRecordDemand demand;    // which evaluations keep records
  std::vector<double> fwall_local, fwall;    // force on each wall (2 per wall): this rank, all
  bigint reduced_step;                       // step at which fwall was summed (-1: not yet)
  BsemExtreme extreme;
  FixBsemShape *fshape;
  ContactHistory *history;
  ContactLaw law;
  std::string who;    // "fix ID bsem/..." for messages
  std::vector<double> xy;    // scratch: global core coordinates of one atom
  std::vector<int> touched;  // local atoms with a contact at the last evaluation
  std::vector<int> near_atoms;    // local atoms within the skin of reach at the last list build
};

}    // namespace LAMMPS_NS

#endif
#endif
