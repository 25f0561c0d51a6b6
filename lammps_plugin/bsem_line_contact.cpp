#include "bsem_line_contact.h"

#include "contact_history.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "lammps.h"
#include "update.h"
#include "utils.h"

using namespace LAMMPS_NS;

/* ---------------------------------------------------------------------- */

BsemLine LAMMPS_NS::bsem_make_line(int wall_id, double c)
{
  BsemLine L;
  L.wall_id = wall_id;
  L.position = c;
  L.velocity[0] = L.velocity[1] = 0.0;
  switch (wall_id) {
    case BSEM_XLO: L.N[0] = 1.0; L.N[1] = 0.0; L.offset = c; break;
    case BSEM_XHI: L.N[0] = -1.0; L.N[1] = 0.0; L.offset = -c; break;
    case BSEM_YLO: L.N[0] = 0.0; L.N[1] = 1.0; L.offset = c; break;
    default: L.N[0] = 0.0; L.N[1] = -1.0; L.offset = -c; break;    // yhi and the bar
  }
  return L;
}

/* ---------------------------------------------------------------------- */

const char *LAMMPS_NS::bsem_wall_name(int wall_id)
{
  switch (wall_id) {
    case BSEM_XLO: return "xlo";
    case BSEM_XHI: return "xhi";
    case BSEM_YLO: return "ylo";
    case BSEM_YHI: return "yhi";
    case BSEM_BAR: return "bar";
    default: return "unknown";
  }
}

/* ---------------------------------------------------------------------- */

static const char *line_axis(const BsemLine &line)
{
  return (line.wall_id == BSEM_XLO || line.wall_id == BSEM_XHI) ? "x" : "y";
}

// "the xlo wall", "the bar"
static std::string line_label(const BsemLine &line)
{
  if (line.wall_id == BSEM_BAR) return "the bar";
  return std::string("the ") + bsem_wall_name(line.wall_id) + " wall";
}

/* ---------------------------------------------------------------------- */

int LAMMPS_NS::bsem_line_contacts(LAMMPS *lmp, const ContactLaw &law, ContactHistory *hist,
                                  const BsemLine &line, int i, const double *xy, int nv,
                                  double a, bool disk, std::vector<ContactRecord> *records,
                                  double fsum[2], BsemExtreme &ext, const std::string &who)
{
  Atom *atom = lmp->atom;
  const double *s = atom->x[i];
  const double *v = atom->v[i];
  const double w = atom->omega[i][2];
  // at the setup of a run the history is read, not advanced (contact_history.h): the force
  // is that of the stored xi, as at the end of the previous step
  const double dt = lmp->update->setupflag ? 0.0 : lmp->update->dt;
  const double *N = line.N;

  // a particle whose centre is past the line has gone through it
  const double dcentre = N[0] * s[0] + N[1] * s[1] - line.offset;
  if (!(dcentre > 0.0))
    lmp->error->one(FLERR,
                    "{}: the centre of particle {} ({}, {}) is on the wrong side of "
                    "{} at {} = {} at step {}: it went through (time step too "
                    "large or kn too small) or started there",
                    who, atom->tag[i], s[0], s[1], line_label(line), line_axis(line),
                    line.position, lmp->update->ntimestep);

  int n = 0;
  for (int k = 0; k < nv; k++) {
    const double X[2] = {xy[2 * k], xy[2 * k + 1]};
    const double d = N[0] * X[0] + N[1] * X[1] - line.offset;
    const double delta = a - d;
    if (!(delta > 0.0)) continue;
    if (delta > a) {
      ext.count++;
      if (delta / a > ext.worst_ratio) ext.worst_ratio = delta / a;
    }
    // u = -N; p = X + (a - delta/2) u
    const double h = a - 0.5 * delta;
    const double p[2] = {X[0] - h * N[0], X[1] - h * N[1]};
    const double r[2] = {p[0] - s[0], p[1] - s[1]};
    const double vrel[2] = {v[0] - w * r[1] - line.velocity[0], v[1] + w * r[0] - line.velocity[1]};
    double *xi = nullptr;
    if (hist && law.has_history()) xi = hist->find_or_add(i, -line.wall_id, k, 0.0);
    double F[2];
    contact_force(law, delta, N, vrel, atom->rmass[i], dt, xi, F);
    atom->f[i][0] += F[0];
    atom->f[i][1] += F[1];
    atom->torque[i][2] += r[0] * F[1] - r[1] * F[0];
    fsum[0] += F[0];
    fsum[1] += F[1];

    n++;
    if (!records) continue;
    ContactRecord rec;
    rec.id = atom->tag[i];
    rec.partner = -line.wall_id;
    rec.p[0] = p[0];
    rec.p[1] = p[1];
    rec.f[0] = F[0];
    rec.f[1] = F[1];
    rec.role = disk ? BSEM_ROLE_DISK : BSEM_ROLE_ACTIVE;
    rec.vertex = k;
    rec.edge = -1;
    rec.delta = delta;
    records->push_back(rec);
  }
  return n;
}

/* ---------------------------------------------------------------------- */

void LAMMPS_NS::bsem_check_line_side(LAMMPS *lmp, int groupbit, const BsemLine &line,
                                     const std::string &who)
{
  Atom *atom = lmp->atom;
  // the first offending atom (smallest tag) over all ranks
  double bad[4] = {-1.0, 0.0, 0.0, 0.0};    // tag, x, y (this rank)
  for (int i = 0; i < atom->nlocal; i++) {
    if (!(atom->mask[i] & groupbit)) continue;
    const double *s = atom->x[i];
    if (!(line.N[0] * s[0] + line.N[1] * s[1] - line.offset > 0.0)) {
      if (bad[0] < 0.0 || (double) atom->tag[i] < bad[0]) {
        bad[0] = (double) atom->tag[i];
        bad[1] = s[0];
        bad[2] = s[1];
      }
    }
  }
  struct { double v; int rank; } in = {bad[0] < 0.0 ? 1e300 : bad[0], lmp->comm->me}, out;
  MPI_Allreduce(&in, &out, 1, MPI_DOUBLE_INT, MPI_MINLOC, lmp->world);
  if (out.v >= 1e300) return;
  MPI_Bcast(bad, 3, MPI_DOUBLE, out.rank, lmp->world);
  const char *side = (line.N[0] + line.N[1] > 0.0) ? ">" : "<";
  lmp->error->all(FLERR,
                  "{}: particle {} at ({}, {}) is on the wrong side of {} at "
                  "{} = {}: its centre must have {} {} {}",
                  who, (long long) bad[0], bad[1], bad[2], line_label(line),
                  line_axis(line), line.position, line_axis(line), side, line.position);
}

/* ---------------------------------------------------------------------- */

void LAMMPS_NS::bsem_report_extreme(LAMMPS *lmp, const BsemExtreme &ext, const std::string &who)
{
  long long n = 0;
  double worst = 0.0;
  MPI_Allreduce(&ext.count, &n, 1, MPI_LONG_LONG, MPI_SUM, lmp->world);
  MPI_Allreduce(&ext.worst_ratio, &worst, 1, MPI_DOUBLE, MPI_MAX, lmp->world);
  if (n > 0 && lmp->comm->me == 0)
    lmp->error->warning(FLERR,
                        "{}: {} wall contact evaluations this run had an overlap beyond the "
                        "sphero-radius (largest delta/a = {:.6g}): time step too large or kn "
                        "too small",
                        who, n, worst);
}
