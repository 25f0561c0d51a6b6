/* pair_style bsem: particle-particle contacts of pybsem spheropolygons and disks
   (docs/contact-model.md 2, 3, 6; docs/commands/pair_bsem.md). */
#include "pair_bsem.h"

#include "contact_history.h"
#include "fix_bsem_shape.h"
#include "pair_history.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "neigh_list.h"
#include "neighbor.h"
#include "update.h"
#include "utils.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>

using namespace LAMMPS_NS;

namespace {
// the paper's table 1 (Computers and Geotechnics 113 (2019) 103087)
constexpr double DEFAULT_KN = 6.0e8;
constexpr double DEFAULT_KT = 1.2e7;
constexpr double DEFAULT_MU = 0.5;
constexpr double DEFAULT_DAMP_NORMAL = 0.0;
constexpr double DEFAULT_DT_SAFETY = 0.2;
}    // namespace

PairBsem::PairBsem(LAMMPS *lmp) :
    Pair(lmp), safety(DEFAULT_DT_SAFETY), fshape(nullptr), history(nullptr),
    pages(new PairHistory(lmp)), n_extreme(0), worst_ratio(0.0), records_at(-1), records_hash(0)
{
  single_enable = 0;
  restartinfo = 1;
  one_coeff = 1;
  no_virial_fdotr_compute = 1;
  finitecutflag = 1;
  claw.kn = DEFAULT_KN;
  claw.kt = DEFAULT_KT;
  claw.mu = DEFAULT_MU;
  claw.damp_normal = DEFAULT_DAMP_NORMAL;
}

PairBsem::~PairBsem()
{
  delete history;
  delete pages;
  if (allocated) {
    memory->destroy(setflag);
    memory->destroy(cutsq);
  }
}

void PairBsem::allocate()
{
  allocated = 1;
  const int n = atom->ntypes;
  memory->create(setflag, n + 1, n + 1, "pair:setflag");
  memory->create(cutsq, n + 1, n + 1, "pair:cutsq");
  for (int i = 1; i <= n; i++)
    for (int j = i; j <= n; j++) setflag[i][j] = 0;
}

/* pair_style bsem kn KN kt KT mu MU [damp_normal ZETA] [dt_safety S] */
void PairBsem::settings(int narg, char **arg)
{
  ContactLaw law;
  law.kn = DEFAULT_KN;
  law.kt = DEFAULT_KT;
  law.mu = DEFAULT_MU;
  law.damp_normal = DEFAULT_DAMP_NORMAL;
  double s = DEFAULT_DT_SAFETY;
  int iarg = 0;
  while (iarg < narg) {
    const std::string key = arg[iarg];
    if (key == "history_slots")
      error->all(FLERR, "pair_style bsem: history_slots is a keyword of fix bsem/shape (the fix "
                        "that owns the per-atom history array)");
    if (key != "kn" && key != "kt" && key != "mu" && key != "damp_normal" && key != "dt_safety")
      error->all(FLERR,
                 "pair_style bsem: unknown keyword {} (known: kn kt mu damp_normal dt_safety)", key);
    if (iarg + 1 >= narg) error->all(FLERR, "pair_style bsem: keyword {} needs a value", key);
    const double val = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
    if (!std::isfinite(val)) error->all(FLERR, "pair_style bsem: {} must be finite, got {}", key, arg[iarg + 1]);
    if (key == "kn") {
      if (!(val > 0.0)) error->all(FLERR, "pair_style bsem: kn must be > 0, got {}", arg[iarg + 1]);
      law.kn = val;
    } else if (key == "kt") {
      if (val < 0.0) error->all(FLERR, "pair_style bsem: kt must be >= 0, got {}", arg[iarg + 1]);
      law.kt = val;
    } else if (key == "mu") {
      if (val < 0.0) error->all(FLERR, "pair_style bsem: mu must be >= 0, got {}", arg[iarg + 1]);
      law.mu = val;
    } else if (key == "damp_normal") {
      if (val < 0.0)
        error->all(FLERR, "pair_style bsem: damp_normal must be >= 0, got {}", arg[iarg + 1]);
      law.damp_normal = val;
    } else {
      if (!(val > 0.0))
        error->all(FLERR, "pair_style bsem: dt_safety must be > 0, got {}", arg[iarg + 1]);
      s = val;
    }
    iarg += 2;
  }
  claw = law;
  safety = s;
  // a new law (pair_style bsem again keeps this instance): the records are not of it
  records.clear();
  records_at = -1;
}

/* pair_coeff * *  (one material) */
void PairBsem::coeff(int narg, char **arg)
{
  if (narg != 2)
    error->all(FLERR, "pair_coeff for pair_style bsem takes no parameters: use pair_coeff * * "
                      "(the material is set by pair_style bsem)");
  if (!allocated) allocate();
  int ilo, ihi, jlo, jhi;
  utils::bounds(FLERR, arg[0], 1, atom->ntypes, ilo, ihi, error);
  utils::bounds(FLERR, arg[1], 1, atom->ntypes, jlo, jhi, error);
  int count = 0;
  for (int i = ilo; i <= ihi; i++)
    for (int j = std::max(jlo, i); j <= jhi; j++) {
      setflag[i][j] = 1;
      count++;
    }
  if (count == 0) error->all(FLERR, "Incorrect args for pair coefficients");
}

void PairBsem::init_style()
{
  if (force->newton_pair)
    error->all(FLERR, "pair_style bsem requires newton off (use the command 'newton off'): "
                      "each rank computes its local atoms' contacts with ghosts itself");
  if (!atom->radius_flag || !atom->rmass_flag || !atom->omega_flag || !atom->torque_flag)
    error->all(FLERR, "pair_style bsem requires atom_style sphere");
  if (!atom->tag_enable)
    error->all(FLERR, "pair_style bsem requires atom IDs (the contact order and the history "
                      "use them): do not use atom_modify id no");
  if (comm->ghost_velocity == 0)
    error->all(FLERR, "pair_style bsem requires ghost velocities: use comm_modify vel yes");

  auto fixes = modify->get_fix_by_style("^bsem/shape$");
  if (fixes.size() != 1)
    error->all(FLERR, "pair_style bsem requires exactly one fix bsem/shape, found {}", fixes.size());
  fshape = dynamic_cast<FixBsemShape *>(fixes[0]);
  if (!fshape) error->all(FLERR, "pair_style bsem: fix bsem/shape is not the pybsem one");

  // masses and radii now, before the neighbour cutoff and the time-step guard need them
  // (pair init runs before fix init)
  fshape->apply_properties();
  check_time_step();

  delete history;
  history = new ContactHistory(lmp);
  pages->invalidate();    // the slots hold the history at every init (between runs)

  neighbor->add_request(this, NeighConst::REQ_SIZE);
  demand.init(lmp);
}

void PairBsem::check_time_step()
{
  const double m_min = fshape->min_mass();
  if (!(m_min > 0.0)) return;    // no atoms yet
  const double dt = update->dt;
  const double limit = safety * 2.0 * std::sqrt(m_min / claw.kn);
  if (dt > limit)
    error->all(FLERR,
               "pair_style bsem: time step dt = {:.6g} s exceeds dt_safety * 2 sqrt(m_min/kn) = "
               "{:.6g} * 2 sqrt({:.6g} kg / {:.6g} N/m) = {:.6g} s; reduce the timestep "
               "(or raise dt_safety)",
               dt, safety, m_min, claw.kn, limit);
}

double PairBsem::init_one(int i, int j)
{
  if (setflag[i][j] == 0) setflag[i][j] = setflag[j][i];
  // size-based list: the largest contact distance of two particles in use
  return 2.0 * fshape->max_bounding_radius();
}

void PairBsem::setup()
{
  n_extreme = 0;
  worst_ratio = 0.0;
  // a frictionless law keeps no history: drop particle slots left by an earlier law, so
  // that a later law with friction does not find them
  if (!claw.has_history() && history) {
    pages->invalidate();
    history->refresh();
    for (int i = 0; i < atom->nlocal; i++) history->clear_owner(i, 1.0);
  }
}

void PairBsem::to_slots()
{
  if (pages->holds_history()) pages->to_slots(list, *history);
}

void PairBsem::report_extremes()
{
  bigint n = n_extreme, ntotal = 0;
  double w = worst_ratio, wmax = 0.0;
  MPI_Allreduce(&n, &ntotal, 1, MPI_LMP_BIGINT, MPI_SUM, world);
  MPI_Allreduce(&w, &wmax, 1, MPI_DOUBLE, MPI_MAX, world);
  if (ntotal > 0 && comm->me == 0)
    error->warning(FLERR,
                   "pair_style bsem: {} contact evaluation(s) this run with an overlap beyond "
                   "the smaller sphero-radius (delta > min(a1, a2)); largest delta/a = {:.6g}. "
                   "The time step may be too large or kn too small",
                   ntotal, wmax);
  n_extreme = 0;
  worst_ratio = 0.0;
}

/* Called by LAMMPS at the end of every run and minimisation (collective): the once-per-run
   report of extreme overlaps (contact-model.md 6). */
void PairBsem::finish()
{
  report_extremes();
}

namespace {
inline unsigned long long mix64(unsigned long long z)
{
  // splitmix64's finaliser
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
inline unsigned long long bits(double v)
{
  unsigned long long u;
  std::memcpy(&u, &v, sizeof u);
  return u;
}
}    // namespace

/* XOR over this rank's local atoms of a hash of (id, x, y, theta): independent of the atom
   order, exact (bit patterns), O(nlocal). */
unsigned long long PairBsem::state_hash() const
{
  const double *th = fshape ? fshape->theta_vector() : nullptr;
  unsigned long long h = mix64((unsigned long long) atom->nlocal);
  for (int i = 0; i < atom->nlocal; i++) {
    unsigned long long z = mix64((unsigned long long) atom->tag[i]);
    z = mix64(z ^ bits(atom->x[i][0]));
    z = mix64(z ^ bits(atom->x[i][1]));
    if (th) z = mix64(z ^ bits(th[i]));
    h ^= z;
  }
  return h;
}

void PairBsem::build_vertex_cache()
{
  const int nall = atom->nlocal + atom->nghost;
  // per shape |edge|^2 in the local frame (for the separating-edge prefilter) and the core
  // circumradius; shapes are added only between runs
  if ((int) shape_den.size() != fshape->nshapes()) {
    shape_den.assign(fshape->nshapes(), {});
    shape_rc.assign(fshape->nshapes(), 0.0);
    blocksize = 0;
    for (int k = 0; k < fshape->nshapes(); k++) {
      const BsemShape &s = fshape->shape(k + 1);
      const int m = (s.nvertex + 1) & ~1;
      shape_rc[k] = s.bounding_radius - s.sphero_radius;
      shape_den[k].assign(m, 0.0);
      if (s.is_disk()) continue;
      blocksize = std::max(blocksize, 4 * m);
      for (int e = 0; e < s.nvertex; e++) {
        const int e1 = (e + 1 == s.nvertex) ? 0 : e + 1;
        const double dx = s.x[e1] - s.x[e], dy = s.y[e1] - s.y[e];
        shape_den[k][e] = dx * dx + dy * dy;
      }
    }
    nslot = 0;
  }
  // slots: a power of two > the span of the cores' use (core_span(): then no core of a
  // local atom is evicted before its last pair) and >= MIN_SLOTS, but no more than needed
  // for all atoms and at most MAX_SLOTS (then shared, i mod nslot); a smaller cache stays
  // in the nearer caches (N = 25 600: 512 slots instead of 2048)
  constexpr int MIN_SLOTS = 64, MAX_SLOTS = 2048;
  if (neighbor->ago == 0 || span < 0) span = core_span();
  int want = MIN_SLOTS;
  while (want <= span && want < nall && want < MAX_SLOTS) want *= 2;
  // the blocks start on a cache line (CBLOCK_PAD doubles of room for it): an octagon's four
  // arrays of 64 bytes are then four lines instead of five
  constexpr int CBLOCK_PAD = 8;
  if (want != nslot || cblock.size() != (size_t) want * blocksize + 2 + CBLOCK_PAD) {
    nslot = want;
    cblock.assign((size_t) nslot * blocksize + 2 + CBLOCK_PAD, 0.0);
    const auto addr = reinterpret_cast<std::uintptr_t>(cblock.data());
    cbase = cblock.data() + ((64 - addr % 64) % 64) / sizeof(double);
    scratch.assign((size_t) blocksize + 2, 0.0);
    ckey.assign(nslot, 0);
    generation = 0;
  }
  // a new evaluation: no slot holds a core of it yet
  generation++;
}

/* The largest distance in storage order between the atoms of a pair of the list (local
   partners j > i in LAMMPS' half newton-off lists: atom j's core is in use from row i to
   its own row j), and between the first and the last row that list a ghost. */
int PairBsem::core_span() const
{
  const int nlocal = atom->nlocal, nghost = atom->nghost;
  std::vector<int> gfirst(nghost, -1);    // the first row that lists a ghost
  int d = 0;
  for (int ii = 0; ii < list->inum; ii++) {
    const int i = list->ilist[ii];
    const int *jlist = list->firstneigh[i];
    for (int jj = 0; jj < list->numneigh[i]; jj++) {
      const int j = jlist[jj] & NEIGHMASK;
      if (j < nlocal) {
        d = std::max(d, std::abs(j - i));
      } else if (j - nlocal < nghost) {
        int &a = gfirst[j - nlocal];
        if (a < 0) a = i;
        d = std::max(d, std::abs(i - a));
      }
    }
  }
  return d;
}

/* Core of atom i: a disk's is its centre; a polygon's is rotated (the formula of
   FixBsemShape::global_vertices) with its edge vectors, the entry past an odd n a copy of
   vertex 0 with a zero edge. */
inline bsem::Core PairBsem::core_of(int i, const BsemShape &s, int shape_index, int busy,
                                    int &slot)
{
  bsem::Core c;
  c.n = s.nvertex;
  if (s.is_disk()) {
    c.x = &atom->x[i][0];
    c.y = &atom->x[i][1];
    c.ex = c.ey = c.den = nullptr;
    slot = -1;
    return c;
  }
  const int n = s.nvertex, m = (n + 1) & ~1;
  slot = i & (nslot - 1);
  const unsigned long long key = (generation << 32) | (unsigned int) i;
  double *gx;
  bool fill;
  if (slot == busy) {
    gx = scratch.data();
    fill = true;
    slot = -1;
  } else {
    gx = cbase + (size_t) slot * blocksize;
    fill = ckey[slot] != key;
    ckey[slot] = key;
  }
  double *gy = gx + m, *ex = gx + 2 * m, *ey = gx + 3 * m;
  if (fill) {
    fshape->global_core(i, gx, gy);
    for (int k = 0; k < n; k++) {
      const int k1 = (k + 1 == n) ? 0 : k + 1;
      ex[k] = gx[k1] - gx[k];
      ey[k] = gy[k1] - gy[k];
    }
    for (int k = n; k < m; k++) {
      gx[k] = gx[0];
      gy[k] = gy[0];
      ex[k] = ey[k] = 0.0;
    }
  }
  c.x = gx;
  c.y = gy;
  c.ex = ex;
  c.ey = ey;
  c.den = shape_den[shape_index - 1].data();
  return c;
}

void PairBsem::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);
  // contact records only for an evaluation that someone reads (contact_record_source.h)
  const bool keep = demand.wanted(lmp);
  if (keep) {
    records.clear();
    records_at = update->ntimestep;
  }

  double **x = atom->x;
  double **v = atom->v;
  double **f = atom->f;
  double **omega = atom->omega;
  double **torque = atom->torque;
  double *rmass = atom->rmass;
  double *radius = atom->radius;
  tagint *tag = atom->tag;
  const int nlocal = atom->nlocal;
  const int *sh = fshape->shape_vector();
  const bool hist = claw.has_history();
  if (hist) pages->begin(list, *history);
  // setup evaluations read the history without advancing it (contact_history.h)
  const double dt = update->setupflag ? 0.0 : update->dt;

  // the core cache of this evaluation (cores rotated at first use); disks use their centre x[i]
  build_vertex_cache();

  const int inum = list->inum;
  const int *ilist = list->ilist;
  const int *numneigh = list->numneigh;
  int **firstneigh = list->firstneigh;

  int ent = 0;    // the neighbour-list entry, in the order of pair_history.h
  for (int ii = 0; ii < inum; ii++) {
    const int i = ilist[ii];
    const int *jlist = firstneigh[i];
    const int jnum = numneigh[i];
    for (int jj = 0; jj < jnum; jj++, ent++) {
      const int j = jlist[jj] & NEIGHMASK;
      if (hist) pages->open(ent);
      // canonical order: P has the lower id, so that every rank does the same arithmetic
      const int P = (tag[i] < tag[j]) ? i : j;
      const int Q = (P == i) ? j : i;
      const double dx = x[Q][0] - x[P][0], dy = x[Q][1] - x[P][1];
      const double radsum = radius[P] + radius[Q];
      if (dx * dx + dy * dy > radsum * radsum * (1.0 + 1e-9)) continue;
      // this entry's contacts of the last evaluation, in the order the search finds them
      int kold = hist ? pages->first(ent) : 0;
      const int kend = hist ? pages->first(ent + 1) : 0;

      const BsemShape &shP = fshape->shape(sh[P]);
      const BsemShape &shQ = fshape->shape(sh[Q]);
      int slotP, slotQ;
      const bsem::Core cP = core_of(P, shP, sh[P], -1, slotP);
      const bsem::Core cQ = core_of(Q, shQ, sh[Q], slotP, slotQ);
      const double sP[2] = {x[P][0], x[P][1]}, sQ[2] = {x[Q][0], x[Q][1]};
      const double aP = shP.sphero_radius, aQ = shQ.sphero_radius;
      const double amin = std::min(aP, aQ);
      const double meff = rmass[P] * rmass[Q] / (rmass[P] + rmass[Q]);
      const bool Plocal = P < nlocal, Qlocal = Q < nlocal;

      auto on_contact = [&](const bsem::PairContact &c) {
        const int A = c.dir ? Q : P;    // the first particle (vertex owner)
        const int B = c.dir ? P : Q;
        const bool Alocal = c.dir ? Qlocal : Plocal, Blocal = c.dir ? Plocal : Qlocal;
        const double r1[2] = {c.p[0] - x[A][0], c.p[1] - x[A][1]};
        const double r2[2] = {c.p[0] - x[B][0], c.p[1] - x[B][1]};
        const double vrel[2] = {(v[A][0] + (-omega[A][2] * r1[1])) - (v[B][0] + (-omega[B][2] * r2[1])),
                                (v[A][1] + omega[A][2] * r1[0]) - (v[B][1] + omega[B][2] * r2[0])};
        double F[2];
        double xi = 0.0;
        if (hist) {
          // key (first id, second id, v): the history carries over when the closest feature
          // changes. Both lists are in (dir, v) order: advance through the old one
          while (kold < kend) {
            const PairHistory::Contact &o = pages->old_contact(kold);
            if (o.dir > c.dir || (o.dir == c.dir && o.code >= c.code)) break;
            kold++;
          }
          if (kold < kend) {
            const PairHistory::Contact &o = pages->old_contact(kold);
            if (o.dir == c.dir && o.code == c.code) xi = o.xi;
          }
          contact_force(claw, c.delta, c.N, vrel, meff, dt, &xi, F);
          pages->add(xi, c.code, c.dir);
        } else {
          contact_force(claw, c.delta, c.N, vrel, meff, dt, nullptr, F);
        }
        if (Alocal) {
          f[A][0] += F[0];
          f[A][1] += F[1];
          torque[A][2] += r1[0] * F[1] - r1[1] * F[0];
        }
        if (Blocal) {
          f[B][0] -= F[0];
          f[B][1] -= F[1];
          torque[B][2] += r2[0] * (-F[1]) - r2[1] * (-F[0]);
        }
        if (evflag) {
          // elastic energy of the two springs; virial (s_A - s_B) F_A; halves for a ghost
          double e = 0.0;
          if (eflag) e = 0.5 * claw.kn * c.delta * c.delta + (hist ? 0.5 * claw.kt * xi * xi : 0.0);
          ev_tally_xyz(A, B, nlocal, 0, e, 0.0, F[0], F[1], 0.0, x[A][0] - x[B][0],
                       x[A][1] - x[B][1], 0.0);
        }
        if (c.delta > amin && Plocal) {
          n_extreme++;
          worst_ratio = std::max(worst_ratio, c.delta / amin);
        }
        if (!keep) return;
        const BsemShape &shA = c.dir ? shQ : shP;
        const BsemShape &shB = c.dir ? shP : shQ;
        if (Alocal) {
          ContactRecord r;
          r.id = tag[A];
          r.partner = tag[B];
          r.p[0] = c.p[0];
          r.p[1] = c.p[1];
          r.f[0] = F[0];
          r.f[1] = F[1];
          r.role = shA.is_disk() ? BSEM_ROLE_DISK : BSEM_ROLE_ACTIVE;
          r.vertex = c.v;
          r.edge = -1;
          r.delta = c.delta;
          r.owner = 1;
          r.pvertex = -1;
          records.push_back(r);
        }
        if (Blocal) {
          ContactRecord r;
          r.id = tag[B];
          r.partner = tag[A];
          r.p[0] = c.p[0];
          r.p[1] = c.p[1];
          r.f[0] = -F[0];
          r.f[1] = -F[1];
          if (shB.is_disk()) {
            r.role = BSEM_ROLE_DISK;
            r.vertex = 0;
            r.edge = -1;
          } else if (c.edge >= 0) {
            r.role = BSEM_ROLE_PASSIVE;
            r.vertex = -1;
            r.edge = c.edge;
          } else {
            r.role = BSEM_ROLE_ACTIVE;
            r.vertex = c.w;
            r.edge = -1;
          }
          r.delta = c.delta;
          r.owner = 0;
          r.pvertex = c.v;
          records.push_back(r);
        }
      };

      bsem::PairContactError err;
      if (!bsem::for_each_pair_contact(cP, sP, shape_rc[sh[P] - 1], aP, cQ, sQ, shape_rc[sh[Q] - 1], aQ,
                                       on_contact, err)) {
        const int A = err.dir ? Q : P, B = err.dir ? P : Q;
        if (err.disk_in_disk)
          error->one(FLERR,
                     "the centre of disk {} is inside disk {}: time step too large or kn too "
                     "small",
                     tag[A], tag[B]);
        error->one(FLERR,
                   "vertex {} of particle {} {} the core of particle {}: time step too "
                   "large or kn too small",
                   err.vertex, tag[A], err.inside ? "inside" : "on", tag[B]);
      }
    }
  }
  if (hist) {
    pages->open(ent);
    pages->end();
  }
  if (keep) records_hash = state_hash();
}

void PairBsem::write_restart(FILE *fp)
{
  write_restart_settings(fp);
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = i; j <= atom->ntypes; j++) fwrite(&setflag[i][j], sizeof(int), 1, fp);
}

void PairBsem::read_restart(FILE *fp)
{
  read_restart_settings(fp);
  allocate();
  const int me = comm->me;
  for (int i = 1; i <= atom->ntypes; i++)
    for (int j = i; j <= atom->ntypes; j++) {
      if (me == 0) utils::sfread(FLERR, &setflag[i][j], sizeof(int), 1, fp, nullptr, error);
      MPI_Bcast(&setflag[i][j], 1, MPI_INT, 0, world);
    }
}

void PairBsem::write_restart_settings(FILE *fp)
{
  const double vals[5] = {claw.kn, claw.kt, claw.mu, claw.damp_normal, safety};
  fwrite(vals, sizeof(double), 5, fp);
}

void PairBsem::read_restart_settings(FILE *fp)
{
  double vals[5];
  if (comm->me == 0) utils::sfread(FLERR, vals, sizeof(double), 5, fp, nullptr, error);
  MPI_Bcast(vals, 5, MPI_DOUBLE, 0, world);
  claw.kn = vals[0];
  claw.kt = vals[1];
  claw.mu = vals[2];
  claw.damp_normal = vals[3];
  safety = vals[4];
}

double PairBsem::memory_usage()
{
  double bytes = Pair::memory_usage();
  bytes += (double) (cblock.capacity() + scratch.capacity()) * sizeof(double);
  bytes += (double) ckey.capacity() * sizeof(unsigned long long);
  bytes += (double) records.capacity() * sizeof(ContactRecord);
  bytes += pages->memory_usage();
  return bytes;
}
