#include "write_contact_dump.h"

#include "bsem_lookup.h"
#include "bsem_quasistatic.h"
#include "contact_record.h"
#include "fix_bsem_shape.h"
#include "pair_bsem.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "fix.h"
#include "modify.h"
#include "update.h"
#include "utils.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <numeric>
#include <vector>

using namespace LAMMPS_NS;

namespace {

// columns of one particle row as gathered (ncontacts is counted on rank 0)
enum { P_ID, P_SHAPE, P_X, P_Y, P_THETA, P_VX, P_VY, P_OMEGA, P_FX, P_FY, P_TORQUE, P_MASS,
       P_INERTIA, P_NCOL };
// columns of one contact row
// (C_NOTOWNER, C_PVERTEX: not written, they order rows with equal (id, partner, vertex, edge))
enum { C_ID, C_PARTNER, C_PX, C_PY, C_FX, C_FY, C_ROLE, C_VERTEX, C_EDGE, C_DELTA, C_NOTOWNER,
       C_PVERTEX, C_NCOL };

const char *role_name(int role)
{
  switch (role) {
    case 0: return "active";
    case 1: return "passive";
    case 2: return "disk";
    default: return "unknown";
  }
}

// Gathers the rows (ncol doubles each) of every rank to rank 0; returns them on rank 0.
std::vector<double> gather_rows(LAMMPS *lmp, const std::vector<double> &mine, int ncol)
{
  const int me = lmp->comm->me, nprocs = lmp->comm->nprocs;
  int nmine = (int) mine.size();
  std::vector<int> counts(nprocs, 0), displs(nprocs, 0);
  MPI_Gather(&nmine, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, lmp->world);
  std::vector<double> all;
  if (me == 0) {
    long long total = 0;
    for (int p = 0; p < nprocs; p++) {
      displs[p] = (int) total;
      total += counts[p];
    }
    if (total > 2000000000LL)
      lmp->error->one(FLERR, "write_contact_dump: too many rows to gather ({} values)", total);
    all.resize(total);
  }
  MPI_Gatherv(mine.data(), nmine, MPI_DOUBLE, all.data(), counts.data(), displs.data(),
              MPI_DOUBLE, 0, lmp->world);
  (void) ncol;
  return all;
}

std::string expand_star(const std::string &file, long long step)
{
  std::string out = file;
  auto pos = out.find('*');
  if (pos != std::string::npos) out.replace(pos, 1, std::to_string(step));
  return out;
}

}    // namespace

/* ---------------------------------------------------------------------- */

void WriteContactDump::command(int narg, char **arg)
{
  if (narg != 1)
    error->all(FLERR, "Illegal write_contact_dump command: expected 'write_contact_dump FILE'{}",
               narg > 1 ? fmt::format(", got an extra argument {}", arg[1]) : "");
  if (domain->box_exist == 0)
    error->all(FLERR, "write_contact_dump command before the simulation box is defined");
  write_bsem_contact_dump(lmp, arg[0]);
}

/* ---------------------------------------------------------------------- */

std::string LAMMPS_NS::write_bsem_contact_dump(LAMMPS *lmp, const std::string &file_pattern)
{
  const std::string caller = "write_contact_dump";
  Atom *atom = lmp->atom;
  Error *error = lmp->error;
  const int me = lmp->comm->me;
  const long long step = lmp->update->ntimestep;
  const std::string file = expand_star(file_pattern, step);

  FixBsemShape *shape = bsem_shape_fix(lmp, caller);
  const ContactLaw &law = bsem_contact_law(lmp, caller);
  if (!atom->omega_flag || !atom->torque_flag || !atom->rmass_flag)
    error->all(FLERR, "write_contact_dump requires atom_style sphere (rmass, omega, torque)");

  // the records must be those of the current step
  std::vector<BsemRecordSource> sources = bsem_record_sources(lmp);
  for (const auto &src : sources) {
    if (src.step < 0)
      error->all(FLERR, "write_contact_dump: {} has no contact records yet (no force evaluation "
                        "since it was defined): run 0 first", src.name);
    if (src.step != step)
      error->all(FLERR, "write_contact_dump: the contact records of {} are from step {}, the "
                        "current step is {}: run 0 first", src.name, src.step, step);
  }

  // ... and of the current positions (same step, but moved by displace_atoms, set, ...)
  {
    PairBsem *pair = bsem_pair(lmp, caller);
    int moved = pair->state_hash() != pair->records_state() ? 1 : 0, any = 0;
    MPI_Allreduce(&moved, &any, 1, MPI_INT, MPI_MAX, lmp->world);
    if (any)
      error->all(FLERR, "write_contact_dump: the particles were moved, added or removed since "
                        "the force evaluation of step {} (displace_atoms, set, create_atoms, "
                        "...): the contact records are stale; run 0 first", step);
  }

  // the criteria: from fix bsem/quasistatic if there is one, else the defaults for all atoms
  BsemQuasistaticState qs;
  auto qsfixes = lmp->modify->get_fix_by_style("^bsem/quasistatic$");
  int dim = 0;
  auto *criteria = qsfixes.empty() ? nullptr
                                   : static_cast<BsemQuasistaticCriteria *>(qsfixes.front()->extract(
                                         BsemQuasistaticCriteria::EXTRACT_NAME, dim));
  if (criteria) {
    qs = criteria->state(lmp);
  } else {
    double eps[4];
    BsemQuasistaticCriteria::default_thresholds(lmp, caller, eps);
    qs = BsemQuasistaticCriteria::evaluate(lmp, 1, eps);    // groupbit 1 = group all
  }

  // my particle rows
  const int nlocal = atom->nlocal;
  std::vector<double> prow;
  prow.reserve((size_t) nlocal * P_NCOL);
  for (int i = 0; i < nlocal; i++) {
    const double row[P_NCOL] = {(double) atom->tag[i], (double) shape->shape_of(i),
                                atom->x[i][0],         atom->x[i][1],
                                shape->theta(i),       atom->v[i][0],
                                atom->v[i][1],         atom->omega[i][2],
                                atom->f[i][0],         atom->f[i][1],
                                atom->torque[i][2],    atom->rmass[i],
                                shape->inertia(i)};
    prow.insert(prow.end(), row, row + P_NCOL);
  }
  // my contact rows
  std::vector<double> crow;
  for (const auto &src : sources)
    for (const ContactRecord &r : *src.records) {
      const double row[C_NCOL] = {(double) r.id,  (double) r.partner, r.p[0],
                                  r.p[1],         r.f[0],             r.f[1],
                                  (double) r.role, (double) r.vertex, (double) r.edge,
                                  r.delta,        r.owner ? 0.0 : 1.0, (double) r.pvertex};
      crow.insert(crow.end(), row, row + C_NCOL);
    }

  std::vector<BsemWallInfo> walls = bsem_walls(lmp, caller);

  std::vector<double> pall = gather_rows(lmp, prow, P_NCOL);
  std::vector<double> call = gather_rows(lmp, crow, C_NCOL);

  long long np = (long long) pall.size() / P_NCOL, nc = (long long) call.size() / C_NCOL;
  int ok = 1;
  std::string why;
  if (me == 0) {
    // sort particles by id, contacts by (id, partner, vertex, edge), ties (contact-model.md
    // 2): the vertex owner's row first, then by the partner's vertex index
    std::vector<long long> pord(np), cord(nc);
    std::iota(pord.begin(), pord.end(), 0);
    std::iota(cord.begin(), cord.end(), 0);
    const double *P = pall.data(), *C = call.data();
    std::sort(pord.begin(), pord.end(),
              [P](long long a, long long b) { return P[a * P_NCOL] < P[b * P_NCOL]; });
    std::sort(cord.begin(), cord.end(), [C](long long a, long long b) {
      const double *x = C + a * C_NCOL, *y = C + b * C_NCOL;
      static const int keys[] = {C_ID, C_PARTNER, C_VERTEX, C_EDGE, C_NOTOWNER, C_PVERTEX,
                                 C_PX, C_PY, C_FX, C_FY, C_DELTA};
      for (int k : keys)
        if (x[k] != y[k]) return x[k] < y[k];
      return false;
    });
    // ncontacts of each particle (contacts are sorted by id)
    std::vector<long long> ncontacts(np, 0);
    {
      long long j = 0;
      for (long long k = 0; k < np; k++) {
        const double id = P[pord[k] * P_NCOL];
        while (j < nc && C[cord[j] * C_NCOL] < id) j++;
        while (j < nc && C[cord[j] * C_NCOL] == id) {
          ncontacts[k]++;
          j++;
        }
      }
    }

    const std::string tmp = file + ".tmp";
    FILE *fp = fopen(tmp.c_str(), "w");
    if (!fp) {
      ok = 0;
      why = fmt::format("cannot open {}: {}", tmp, strerror(errno));
    } else {
      const double time =
          lmp->update->atime + (double) (step - lmp->update->atimestep) * lmp->update->dt;
      fprintf(fp, "ITEM: BSEM CONTACT DUMP\n1\n");
      fprintf(fp, "ITEM: TIMESTEP\n%lld %.17g\n", step, time);
      fprintf(fp, "ITEM: UNITS\nsi\n");
      fprintf(fp, "ITEM: MATERIAL\nkn %.17g kt %.17g mu %.17g damp_normal %.17g density %.17g "
                  "thickness %.17g\n",
              law.kn, law.kt, law.mu, law.damp_normal, shape->density(), shape->thickness());
      fprintf(fp, "ITEM: QUASISTATIC\n%d %.17g %.17g %.17g %.17g\n", qs.flag, qs.max_force,
              qs.max_torque, qs.max_velocity, qs.max_omega);
      fprintf(fp, "ITEM: SHAPES %d\n", shape->nshapes());
      for (int s = 1; s <= shape->nshapes(); s++) {
        const BsemShape &sh = shape->shape(s);
        fprintf(fp, "%d %s %.17g %d", s, sh.name.c_str(), sh.sphero_radius, sh.nvertex);
        for (int v = 0; v < sh.nvertex; v++) fprintf(fp, " %.17g %.17g", sh.x[v], sh.y[v]);
        fprintf(fp, "\n");
      }
      fprintf(fp, "ITEM: WALLS %d\n", (int) walls.size());
      for (const auto &w : walls) fprintf(fp, "%d %s %.17g\n", w.partner, w.name.c_str(), w.position);
      fprintf(fp, "ITEM: PARTICLES %lld\n", np);
      fprintf(fp, "id shape x y theta vx vy omega fx fy torque mass inertia ncontacts\n");
      for (long long k = 0; k < np; k++) {
        const double *r = P + pord[k] * P_NCOL;
        fprintf(fp, "%lld %lld", (long long) r[P_ID], (long long) r[P_SHAPE]);
        for (int c = P_X; c < P_NCOL; c++) fprintf(fp, " %.17g", r[c]);
        fprintf(fp, " %lld\n", ncontacts[k]);
      }
      fprintf(fp, "ITEM: CONTACTS %lld\n", nc);
      fprintf(fp, "id partner px py fx fy role vertex edge delta\n");
      for (long long k = 0; k < nc; k++) {
        const double *r = C + cord[k] * C_NCOL;
        fprintf(fp, "%lld %lld %.17g %.17g %.17g %.17g %s %d %d %.17g\n", (long long) r[C_ID],
                (long long) r[C_PARTNER], r[C_PX], r[C_PY], r[C_FX], r[C_FY],
                role_name((int) r[C_ROLE]), (int) r[C_VERTEX], (int) r[C_EDGE], r[C_DELTA]);
      }
      const bool werr = ferror(fp) != 0;
      const bool cerr = fclose(fp) != 0;
      if (werr || cerr) {
        ok = 0;
        why = fmt::format("error writing {}: {}", tmp, strerror(errno));
        remove(tmp.c_str());
      } else if (rename(tmp.c_str(), file.c_str()) != 0) {
        ok = 0;
        why = fmt::format("cannot rename {} to {}: {}", tmp, file, strerror(errno));
        remove(tmp.c_str());
      }
    }
  }
  MPI_Bcast(&ok, 1, MPI_INT, 0, lmp->world);
  if (!ok) {
    // only rank 0 knows why: send the message to every rank, then stop all together
    int n = (int) why.size();
    MPI_Bcast(&n, 1, MPI_INT, 0, lmp->world);
    why.resize(n);
    MPI_Bcast(&why[0], n, MPI_CHAR, 0, lmp->world);
    error->all(FLERR, "write_contact_dump: {}", why);
  }
  if (me == 0)
    utils::logmesg(lmp, "wrote contact dump {} ({} particles, {} contacts)\n", file, np, nc);
  return file;
}
