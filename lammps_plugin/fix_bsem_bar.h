/* fix ID group bsem/bar y Y0 force FY mass M [damping C] [velocity V0]

   The loading bar of the paper's uniaxial test (docs/contact-model.md 4,
   docs/commands/fix_bsem_bar.md): a rigid horizontal line y = y_bar(t) above the particles
   of the group, of mass M, moving only in y under the applied force FY, the particles'
   reactions and an optional viscous damping -C v_bar, by velocity-Verlet in the order of
   contact-model.md 5. Its state (y, v, reaction) is saved in restart files. */
#ifdef FIX_CLASS
// clang-format off
FixStyle(bsem/bar,FixBsemBar);
// clang-format on
#else
#ifndef BSEM_FIX_BSEM_BAR_H
#define BSEM_FIX_BSEM_BAR_H

#include "fix.h"

#include "bsem_line_contact.h"
#include "contact_record_source.h"

#include <string>
#include <vector>

namespace LAMMPS_NS {

class ContactHistory;
class FixBsemShape;

class FixBsemBar : public Fix, public ContactRecordSource {
 public:
  FixBsemBar(class LAMMPS *, int, char **);
  ~FixBsemBar() override;
  int setmask() override;
  void init() override;
  void setup(int) override;
  void initial_integrate(int) override;
  void post_force(int) override;
  void final_integrate() override;
  void post_run() override;
  void reset_dt() override;
  double compute_scalar() override;
  double compute_vector(int) override;
  void write_restart(FILE *) override;
  void restart(char *) override;

  // ContactRecordSource
  const std::vector<ContactRecord> &contact_records() const override { return records; }
  bigint records_step() const override { return rec_step; }    // -1: no evaluation yet
  void append_lines(std::vector<BsemWallInfo> &out) const override;

  double position() const { return ybar; }
  double velocity() const { return vbar; }
  double applied_force() const { return fapplied; }
  double reaction_y() const { return reaction[1]; }    // force of the particles on the bar

 private:
  double ybar, vbar;         // position and velocity of the bar
  double fapplied;           // FY
  double mass, damping;
  double reaction[2];        // force of the particles on the bar (summed over ranks)
  int ncontact;              // contacts with the bar (all ranks)
  std::vector<ContactRecord> records;
  bigint rec_step;
  ContactRecordDemand demand;    // which evaluations keep records
  BsemExtreme extreme;
  FixBsemShape *fshape;
  ContactHistory *history;
  ContactLaw law;
  std::string who;    // "fix ID bsem/..." for messages
  std::vector<double> xy;
  std::vector<int> touched;    // local atoms with a contact at the last evaluation
  double dtf;
  // the time-step stability of the bar on its contacts (check_stability): the largest number
  // of contacts checked in this run, and whether this run has warned
  int nc_checked;
  bool stability_warned;
  void check_stability(double sqrt_mass_sum);

  // the bar's viscous force -C v_bar, taken at the force evaluation (half-step velocity) and
  // used for the two half kicks around it, as a force in atom->f would be; kept (not
  // recomputed) at the setup of a run when known, so runs and restarts continue exactly
  double fdamp;
  bool have_fdamp;
  double total_force() const { return fapplied + reaction[1] + fdamp; }
};

}    // namespace LAMMPS_NS

#endif
#endif
