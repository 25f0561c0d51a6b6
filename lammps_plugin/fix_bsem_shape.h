/* fix ID group bsem/shape FILE density RHO [thickness T] [history_slots N]
   fix_modify ID add_shape NAME sphero_radius A [density RHO] vertices N x1 y1 ... xN yN

   Shape templates and per-atom shape data of pybsem (docs/commands/fix_bsem_shape.md).
   Creates two fix property/atom (IDs <ID>_PROPS and <ID>_HIST) holding
     i_shape          shape index, 1-based as in the shape file (ghost yes)
     d_theta          orientation (rad), local to global (ghost yes, forwarded every step)
     d2_bsem_history  contact-history slots (contact_history.h; ghost no)
   so that migration, restarts and read_data are LAMMPS' own. apply_properties() (called
   from init() and from pair bsem's init_style) checks every atom's shape index and sets
   rmass = density * area * thickness (the shape's own density if it has one) and
   radius = bounding radius. Shapes added by fix_modify add_shape (same on every rank,
   between runs) follow the file's; they are written to restart files and come back when
   the fix is defined again after read_restart.
   Before atoms migrate (pre_exchange) and at the end of every run (post_run) it has pair
   bsem write the history it keeps per neighbour-list entry back into d2_bsem_history
   (history_store.h), so that the slots are the state at every run boundary.
   Ghost orientations: d_theta goes with the ghosts at every list build (ghost yes) and this
   fix forward-communicates it at the setup of a run (setup_pre_force()); between list
   builds fix bsem/nve2d advances the ghosts' theta as their owners advanced it (bit for
   bit), so no per-step communication of d_theta is needed. */
#ifdef FIX_CLASS
// clang-format off
FixStyle(bsem/shape,FixBsemShape);
// clang-format on
#else
#ifndef BSEM_FIX_BSEM_SHAPE_H
#define BSEM_FIX_BSEM_SHAPE_H

#include "fix.h"
#include "shape_library.h"

#include <string>
#include <vector>

namespace LAMMPS_NS {

class FixBsemShape : public Fix {
 public:
  FixBsemShape(class LAMMPS *, int, char **);
  ~FixBsemShape() override;
  int setmask() override;
  void post_constructor() override;
  void init() override;
  void setup_pre_force(int) override;
  void pre_force(int) override;
  // pair bsem's per-neighbour history back into the slots (history_store.h)
  void setup_pre_exchange() override;
  void pre_exchange() override;
  void min_pre_exchange() override;
  void post_run() override;
  void write_restart(FILE *) override;
  void restart(char *) override;
  int modify_param(int, char **) override;
  double compute_scalar() override;    // the number of shapes
  int pack_forward_comm(int, int *, double *, int, int *) override;
  void unpack_forward_comm(int, int, double *) override;

  // checks shape indices (error naming the atom id and value), sets rmass and radius of
  // every local atom in the group, and the global a_min, m_min; collective
  void apply_properties();

  int nshapes() const { return (int) shapes.size(); }
  const BsemShape &shape(int index1) const { return shapes[index1 - 1]; }    // 1-based
  int shape_of(int i) const;          // shape index (1-based) of local or ghost atom i
  double theta(int i) const;          // orientation of local or ghost atom i
  double inertia(int i) const;        // rmass[i] * inertia_per_mass of its shape
  // the 2*nvertex global coordinates X = s + R(theta) v of atom i's core vertices
  void global_vertices(int i, double *xy) const;
  // the same coordinates into separate arrays gx[k], gy[k]
  void global_core(int i, double *gx, double *gy) const;
  double min_sphero_radius() const { return a_min; }    // over the shapes in use (all atoms)
  double min_mass() const { return m_min; }             // over all atoms (after apply_properties)
  double max_bounding_radius() const { return rb_max; } // over the shapes in use
  double min_width() const { return w_min; }            // bsem_shape_width, shapes in use
  double thickness() const { return thick; }
  double density() const { return rho; }
  double density_of(const BsemShape &s) const { return s.density > 0.0 ? s.density : rho; }
  int nfile_shapes() const { return nfile; }    // shapes 1..nfile are the file's
  const std::string &file() const { return path; }
  int history_slots() const { return nslots; }
  int *shape_vector() const;         // atom->ivector of i_shape
  double *theta_vector() const;      // atom->dvector of d_theta

 private:
  std::string path;
  double rho, thick;
  int nslots;
  std::vector<BsemShape> shapes;
  double a_min, m_min, rb_max, w_min;
  int nfile;    // how many of shapes come from the file; the rest were added
  std::string id_props, id_hist;
  int ishape, itheta, ihist;
  void find_indices();
  void history_to_slots();
  void append_shape(const BsemShape &s, const char *what);
};

}    // namespace LAMMPS_NS

#endif
#endif
