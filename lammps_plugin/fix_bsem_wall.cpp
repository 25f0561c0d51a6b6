#include "fix_bsem_wall.h"

#include "bsem_lookup.h"
#include "contact_history.h"
#include "fix_bsem_shape.h"

#include "atom.h"
#include "domain.h"
#include "error.h"
#include "neighbor.h"
#include "update.h"
#include "utils.h"

#include <cstring>

using namespace LAMMPS_NS;
using namespace FixConst;

/* ---------------------------------------------------------------------- */

FixBsemWall::FixBsemWall(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), rec_step(-1), reduced_step(-1), fshape(nullptr), history(nullptr)
{
  if (narg < 4)
    error->all(FLERR, "Illegal fix bsem/wall command: expected 'fix ID group bsem/wall "
                      "xlo X | xhi X | ylo Y | yhi Y ...' (at least one wall)");
  int iarg = 3;
  while (iarg < narg) {
    int id = 0;
    if (strcmp(arg[iarg], "xlo") == 0) id = BSEM_XLO;
    else if (strcmp(arg[iarg], "xhi") == 0) id = BSEM_XHI;
    else if (strcmp(arg[iarg], "ylo") == 0) id = BSEM_YLO;
    else if (strcmp(arg[iarg], "yhi") == 0) id = BSEM_YHI;
    else
      error->all(FLERR, "Illegal fix bsem/wall command: unknown keyword {} (expected xlo, xhi, "
                        "ylo or yhi)", arg[iarg]);
    if (iarg + 2 > narg)
      error->all(FLERR, "Illegal fix bsem/wall command: keyword {} needs a position", arg[iarg]);
    const double c = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
    for (const auto &w : walls)
      if (w.wall_id == id)
        error->all(FLERR, "Illegal fix bsem/wall command: wall {} given twice", arg[iarg]);
    walls.push_back(bsem_make_line(id, c));
    iarg += 2;
  }
  // walls facing each other must leave room between them
  double lo[2] = {-1e300, -1e300}, hi[2] = {1e300, 1e300};
  for (const auto &w : walls) {
    if (w.wall_id == BSEM_XLO) lo[0] = w.position;
    if (w.wall_id == BSEM_XHI) hi[0] = w.position;
    if (w.wall_id == BSEM_YLO) lo[1] = w.position;
    if (w.wall_id == BSEM_YHI) hi[1] = w.position;
  }
  for (int k = 0; k < 2; k++)
    if (!(lo[k] < hi[k]))
      error->all(FLERR, "Illegal fix bsem/wall command: {}lo = {} is not below {}hi = {}",
                 k ? "y" : "x", lo[k], k ? "y" : "x", hi[k]);

  vector_flag = 1;
  size_vector = 2 * (int) walls.size();
  global_freq = 1;
  extvector = 1;
  fwall_local.assign(size_vector, 0.0);
  fwall.assign(size_vector, 0.0);
}

/* ---------------------------------------------------------------------- */

FixBsemWall::~FixBsemWall()
{
  delete history;
}

/* ---------------------------------------------------------------------- */

int FixBsemWall::setmask()
{
  return POST_FORCE;
}

/* ---------------------------------------------------------------------- */

void FixBsemWall::init()
{
  who = fmt::format("fix {} bsem/wall", id);
  if (domain->dimension != 2) error->all(FLERR, "{} requires dimension 2", who);
  if (!(atom->omega_flag && atom->torque_flag && atom->rmass_flag))
    error->all(FLERR, "{} requires atom_style sphere (rmass, omega, torque)", who);
  law = bsem_contact_law(lmp, who);
  fshape = bsem_shape_fix(lmp, who);
  delete history;
  history = new ContactHistory(lmp);
  bsem_walls(lmp, who);    // error if another fix defines one of these walls
  extreme = BsemExtreme();
  demand.init(lmp);
}

/* ---------------------------------------------------------------------- */

void FixBsemWall::setup(int vflag)
{
  for (const auto &w : walls) bsem_check_line_side(lmp, groupbit, w, who);
  // a frictionless law keeps no history: drop wall slots left by an earlier law (as pair bsem)
  if (!law.has_history()) {
    history->refresh();
    for (int i = 0; i < atom->nlocal; i++)
      for (const auto &w : walls) history->clear_owner(i, -w.wall_id);
  }
  post_force(vflag);
}

/* ---------------------------------------------------------------------- */

void FixBsemWall::post_force(int /*vflag*/)
{
  const int nlocal = atom->nlocal;
  const int *mask = atom->mask;
  const bool hist = law.has_history();
  if (hist) history->refresh();

  // contact records only for an evaluation that someone reads (contact_record_source.h)
  const bool keep = demand.wanted(lmp);
  if (keep) {
    records.clear();
    rec_step = update->ntimestep;
  }
  std::fill(fwall_local.begin(), fwall_local.end(), 0.0);
  // history: only an atom with a contact now, or with one at the last evaluation, can hold
  // slots of these walls (the others were forgotten then), so only those are compacted;
  // every atom at the setup of a run and when atoms were exchanged or sorted (reneighbouring)
  const bool all_atoms = update->setupflag || update->whichflag != 1 || neighbor->ago == 0;
  std::vector<int> previous;
  previous.swap(touched);
  const int *shape_index = fshape->shape_vector();
  double **x = atom->x;
  const int nwall = (int) walls.size();
  // the atoms that can reach a wall before the next list build: those within the skin of
  // reach at the last one (LAMMPS rebuilds before any atom has moved half the skin); every
  // atom is visited, and the list made again, at setup, at each list build, and at every step
  // when the lists are not built on displacement (neigh_modify check no, once yes)
  const bool scan_all = all_atoms || !neighbor->dist_check || neighbor->build_once;
  if (scan_all) near_atoms.clear();
  const double margin = neighbor->skin;
  auto visit = [&](int i) {
    const BsemShape &sh = fshape->shape(shape_index[i]);
    const double xi0 = x[i][0], xi1 = x[i][1];
    bool have_xy = false;    // the core vertices, computed only for a particle near a wall
    bool near = false;       // within the skin of reach of a wall
    int ncontact = 0;
    for (int k = 0; k < nwall; k++) {
      const BsemLine &w = walls[k];
      // quick reject: no point of the particle within reach of the line
      const double dc = w.N[0] * xi0 + w.N[1] * xi1 - w.offset;
      if (dc < sh.bounding_radius || !(dc > 0.0)) {
        double fsum[2] = {0.0, 0.0};
        if (!have_xy) {
          xy.resize(2 * sh.nvertex);
          fshape->global_vertices(i, xy.data());
          have_xy = true;
        }
        ncontact += bsem_line_contacts(lmp, law, hist ? history : nullptr, w, i, xy.data(),
                                       sh.nvertex, sh.sphero_radius, sh.is_disk(),
                                       keep ? &records : nullptr, fsum, extreme, who);
        // the force on the wall is minus the force on the particle (a particle out of
        // reach adds nothing: x - 0 = x)
        fwall_local[2 * k] -= fsum[0];
        fwall_local[2 * k + 1] -= fsum[1];
      }
      if (hist && (have_xy || all_atoms)) history->end_step(i, -w.wall_id);
      near = near || !(dc >= sh.bounding_radius + margin);
    }
    if (ncontact) touched.push_back(i);
    if (scan_all && near) near_atoms.push_back(i);
  };
  if (scan_all) {
    for (int i = 0; i < nlocal; i++)
      if (mask[i] & groupbit) visit(i);
  } else {
    for (int i : near_atoms) visit(i);
  }
  // end_step is idempotent: an atom compacted above is left as it is
  if (hist && !all_atoms)
    for (int i : previous)
      for (const auto &w : walls) history->end_step(i, -w.wall_id);
  reduced_step = -1;
}

/* ---------------------------------------------------------------------- */

void FixBsemWall::post_run()
{
  bsem_report_extreme(lmp, extreme, who);
  extreme = BsemExtreme();
}

/* ---------------------------------------------------------------------- */

void FixBsemWall::append_lines(std::vector<BsemWallInfo> &out) const
{
  for (const BsemLine &l : walls)
    out.push_back({-l.wall_id, bsem_wall_name(l.wall_id), l.position, id});
}

/* ---------------------------------------------------------------------- */

double FixBsemWall::compute_vector(int n)
{
  if (reduced_step != update->ntimestep || reduced_step < 0) {
    MPI_Allreduce(fwall_local.data(), fwall.data(), size_vector, MPI_DOUBLE, MPI_SUM, world);
    reduced_step = update->ntimestep;
  }
  return fwall[n];
}
