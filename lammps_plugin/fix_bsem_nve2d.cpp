/* fix bsem/nve2d: velocity-Verlet in 2D with Cundall local damping and a viscous drag
   (docs/contact-model.md 5; docs/commands/fix_bsem_nve2d.md). */
#include "fix_bsem_nve2d.h"

#include "fix_bsem_shape.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "modify.h"
#include "neighbor.h"
#include "output.h"
#include "update.h"
#include "utils.h"

#include <cmath>
#include <sched.h>
#include <string>

using namespace LAMMPS_NS;
using namespace FixConst;

namespace {
// D(f, v) = f - alpha |f| sign(v) - gm v, sign(0) = 0, with gm = gamma m (gamma I for the
// torque) and v the velocity before the half-kick
inline double damped(double fv, double vel, double alpha, double gm)
{
  double out = fv;
  if (alpha != 0.0) {
    const double s = (vel > 0.0) ? 1.0 : ((vel < 0.0) ? -1.0 : 0.0);
    out = fv - alpha * std::fabs(fv) * s;
  }
  if (gm != 0.0) out -= gm * vel;
  return out;
}
}    // namespace

/* One damped half-kick of a particle of mass m and moment of inertia I (contact-model.md
   section 5): v += dt/2 D(F, v)/m, omega += dt/2 D(tau, omega)/I; the out-of-plane
   components are zeroed. Inlined into both integration loops (as a call it cost 53
   instructions per atom and half-step in callgrind, N = 400); without damping (DAMPED
   false: alpha = gamma = 0, so D(F, v) = F exactly) the loops skip the damping's tests. */
template <bool DAMPED>
[[gnu::always_inline]] inline void FixBsemNVE2D::half_kick(double m, double I, double *vi,
                                                           double *omegai, const double *fi,
                                                           double tau) const
{
  if (!DAMPED) {
    vi[0] += dtf * fi[0] / m;
    vi[1] += dtf * fi[1] / m;
    vi[2] = 0.0;
    omegai[2] += dtf * tau / I;
    omegai[0] = 0.0;
    omegai[1] = 0.0;
    return;
  }
  const double gm = gamma * m, gI = gamma * I;
  vi[0] += dtf * damped(fi[0], vi[0], alpha, gm) / m;
  vi[1] += dtf * damped(fi[1], vi[1], alpha, gm) / m;
  vi[2] = 0.0;
  omegai[2] += dtf * damped(tau, omegai[2], alpha, gI) / I;
  omegai[0] = 0.0;
  omegai[1] = 0.0;
}

FixBsemNVE2D::FixBsemNVE2D(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), alpha(0.0), gamma(0.0), dtv(0.0), dtf(0.0), fshape(nullptr), warned(false),
    disp_req(MPI_REQUEST_NULL)
{
  int iarg = 3;
  while (iarg < narg) {
    const std::string key = arg[iarg];
    if (key == "damp_local") {
      if (iarg + 1 >= narg) error->all(FLERR, "Fix bsem/nve2d: keyword damp_local needs a value");
      alpha = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      if (!(alpha >= 0.0 && alpha < 1.0))
        error->all(FLERR, "Fix bsem/nve2d: damp_local must be in [0, 1), got {}", arg[iarg + 1]);
      iarg += 2;
    } else if (key == "damp_viscous") {
      if (iarg + 1 >= narg)
        error->all(FLERR, "Fix bsem/nve2d: keyword damp_viscous needs a value");
      gamma = utils::numeric(FLERR, arg[iarg + 1], false, lmp);
      if (!(gamma >= 0.0) || !std::isfinite(gamma))
        error->all(FLERR, "Fix bsem/nve2d: damp_viscous must be a finite rate >= 0 (1/s), got {}",
                   arg[iarg + 1]);
      iarg += 2;
    } else {
      error->all(FLERR, "Fix bsem/nve2d: unknown keyword {} (known: damp_local damp_viscous)",
                 key);
    }
  }
  if (domain->dimension != 2) error->all(FLERR, "Fix bsem/nve2d requires dimension 2");
  if (!atom->rmass_flag || !atom->omega_flag || !atom->torque_flag)
    error->all(FLERR, "Fix bsem/nve2d requires atom_style sphere");
  time_integrate = 1;
}

int FixBsemNVE2D::setmask()
{
  int mask = 0;
  mask |= INITIAL_INTEGRATE;
  mask |= PRE_FORCE;
  mask |= FINAL_INTEGRATE;
  return mask;    // post_run() is called for every fix without a mask bit
}

/* Ghost orientations: advanced as their owners advanced them in initial_integrate(), with
   the omega_z of this step's forward communication, theta += dt omega: bit for bit the
   owner's value (the same operands, the same expression), so that d_theta needs no
   communication of its own per step. At a list build the ghosts were just sent with the
   owners' current theta (fix bsem/shape's d_theta is a ghost property): nothing to add. */
void FixBsemNVE2D::pre_force(int)
{
  if (neighbor->ago == 0) return;
  double *theta = fshape->theta_vector();
  double **omega = atom->omega;
  const int *mask = atom->mask;
  const int nall = atom->nlocal + atom->nghost;
  for (int i = atom->nlocal; i < nall; i++)
    if (mask[i] & groupbit) theta[i] += dtv * omega[i][2];
}

void FixBsemNVE2D::init()
{
  auto fixes = modify->get_fix_by_style("^bsem/shape$");
  if (fixes.size() != 1)
    error->all(FLERR, "Fix bsem/nve2d requires exactly one fix bsem/shape, found {}", fixes.size());
  fshape = dynamic_cast<FixBsemShape *>(fixes[0]);
  if (!fshape) error->all(FLERR, "Fix bsem/nve2d: fix bsem/shape is not the pybsem one");
  complete_kick();    // none is pending after a run (post_run); kept for safety
  reset_dt();
}

void FixBsemNVE2D::setup(int)
{
  warned = false;    // the displacement warning is given once per run
  // the fixes that may read v or omega between this fix's final_integrate() and the next
  // initial_integrate() (a fix deleted or added between runs changes the list)
  readers.clear();
  for (int k = 0; k < modify->nfix; k++)
    if (modify->fix[k] != this && (modify->fmask[k] & END_OF_STEP))
      readers.push_back(modify->fix[k]);
}

void FixBsemNVE2D::post_run()
{
  complete_kick();
}

/* Whether the second half-kick of this step may wait for the next initial_integrate():
   nothing reads v or omega before it (no output, no end_of_step fix due at this step) and
   this is not the run's last step (a run stopped early, e.g. by a timeout, completes the
   kick in post_run()). */
bool FixBsemNVE2D::may_defer() const
{
  const bigint step = update->ntimestep;
  if (step >= update->laststep || step == output->next) return false;
  for (const Fix *fx : readers)
    if (fx->nevery > 0 && step % fx->nevery == 0) return false;
  return true;
}

void FixBsemNVE2D::complete_kick()
{
  if (!pending) return;
  pending = false;
  if (alpha != 0.0 || gamma != 0.0)
    second_half<true>();
  else
    second_half<false>();
}

void FixBsemNVE2D::reset_dt()
{
  dtv = update->dt;
  dtf = 0.5 * update->dt;
}

/* v += dt/2 D(F, v)/m, omega += dt/2 D(tau, omega)/I, s += dt v, theta += dt omega */
void FixBsemNVE2D::initial_integrate(int)
{
  const bool carry = pending;
  pending = false;
  const bool damp = alpha != 0.0 || gamma != 0.0;
  if (carry) {
    if (damp)
      first_half<true, true>();
    else
      first_half<false, true>();
  } else {
    if (damp)
      first_half<true, false>();
    else
      first_half<false, false>();
  }
}

/* CARRY: the last step's second half-kick was deferred (may_defer()); it is applied here,
   atom by atom right before the first half-kick, with the same operands (f and torque are
   those of the last evaluation until the forces are cleared after this pass) and so with
   the same result as in a pass of its own, one pass over the per-atom arrays fewer. */
template <bool DAMPED, bool CARRY> void FixBsemNVE2D::first_half()
{
  double **x = atom->x, **v = atom->v, **f = atom->f;
  double **omega = atom->omega, **torque = atom->torque;
  double *rmass = atom->rmass;
  double *theta = fshape->theta_vector();
  const int *mask = atom->mask;
  const double *radius = atom->radius;
  const int *sh = fshape->shape_vector();
  const int nlocal = atom->nlocal;
  double smax = 0.0;    // the largest (|v| + |omega| r) dt of this step (contact-model.md 6)
  int imax = -1;
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    // I = fshape->inertia(i): rmass times the shape's inertia per mass
    const double I = rmass[i] * fshape->shape(sh[i]).inertia_per_mass;
    if (CARRY) half_kick<DAMPED>(rmass[i], I, v[i], omega[i], f[i], torque[i][2]);
    half_kick<DAMPED>(rmass[i], I, v[i], omega[i], f[i], torque[i][2]);
    x[i][0] += dtv * v[i][0];
    x[i][1] += dtv * v[i][1];
    theta[i] += dtv * omega[i][2];
    const double s = (std::sqrt(v[i][0] * v[i][0] + v[i][1] * v[i][1]) +
                      std::fabs(omega[i][2]) * radius[i]) * dtv;
    const double sv = (s == s) ? s : HUGE_VAL;    // a NaN velocity: the largest
    if (imax < 0 || sv > smax) {
      smax = sv;
      imax = i;
    }
  }
  start_displacement_check(smax, imax);
}

/* contact-model.md 6: two particles close by at most 2 s_max per step. 2 s_max > a_min/2:
   a warning once per run; 2 s_max > w_min/2: an error (they may pass through each other).
   Collective: every rank starts it in every initial_integrate() and finishes it in the
   final_integrate() of the same step (serial runs finish it at once). */
void FixBsemNVE2D::start_displacement_check(double smax_local, int imax)
{
  disp_in.value = (imax < 0) ? -1.0 : smax_local;    // -1: no integrated atom on this rank
  disp_in.rank = comm->me;
  disp_info[0] = disp_info[1] = disp_info[2] = disp_info[3] = 0.0;
  if (imax >= 0) {
    const double *vi = atom->v[imax];
    disp_info[0] = (double) atom->tag[imax];
    disp_info[1] = std::sqrt(vi[0] * vi[0] + vi[1] * vi[1]);
    disp_info[2] = std::fabs(atom->omega[imax][2]);
    disp_info[3] = atom->radius[imax];
  }
  if (comm->nprocs > 1) {
    MPI_Iallreduce(&disp_in, &disp_out, 1, MPI_DOUBLE_INT, MPI_MAXLOC, world, &disp_req);
  } else {
    disp_out = disp_in;
    finish_displacement_check();
  }
}

void FixBsemNVE2D::finish_displacement_check()
{
  if (disp_req != MPI_REQUEST_NULL) {
    // MPI_Test and sched_yield rather than MPI_Wait: on a machine with more runnable
    // processes than cores MPI_Wait's busy wait kept the core from the rank it waited for
    // (2 ranks, N = 400, load 4: 0.04-0.15 M particle-steps/s against 0.7-2.3 with the
    // yield, 0.1-1.2 with the blocking MPI_Allreduce)
    int done = 0;
    MPI_Test(&disp_req, &done, MPI_STATUS_IGNORE);
    while (!done) {
      sched_yield();
      MPI_Test(&disp_req, &done, MPI_STATUS_IGNORE);
    }
  }
  const double amin = fshape->min_sphero_radius(), wmin = fshape->min_width();
  const double s2 = 2.0 * disp_out.value;
  const bool bad = s2 > 0.5 * wmin;
  if (!bad && (warned || !(s2 > 0.5 * amin))) return;

  // the particle: id, |v|, |omega|, r from its owner
  double info[4] = {0.0, 0.0, 0.0, 0.0};
  if (comm->me == disp_out.rank)
    for (int k = 0; k < 4; k++) info[k] = disp_info[k];
  if (comm->nprocs > 1) MPI_Bcast(info, 4, MPI_DOUBLE, disp_out.rank, world);
  const double speed = info[1] + info[2] * info[3];    // |v| + |omega| r
  // the time steps that keep 2 (|v| + |omega| r) dt below w_min/2 and a_min/2
  const double dt_err = (speed > 0.0) ? 0.25 * wmin / speed : 0.0;
  const double dt_warn = (speed > 0.0) ? 0.25 * amin / speed : 0.0;
  if (bad)
    error->all(FLERR,
               "Fix bsem/nve2d: particle {} moves {:.6g} m in one step at step {} (|v| = {:.6g} "
               "m/s, |omega| = {:.6g} rad/s, bounding radius {:.6g} m, dt = {:.6g} s): two such "
               "particles close by 2 s = {:.6g} m > w_min/2 = {:.6g} m per step and can pass "
               "through each other (w_min the narrowest particle width); reduce the timestep "
               "below {:.6g} s (below {:.6g} s for overlaps under a_min)",
               (long long) info[0], disp_out.value, update->ntimestep, info[1], info[2], info[3],
               update->dt, s2, 0.5 * wmin, dt_err, dt_warn);
  warned = true;
  if (comm->me == 0)
    error->warning(FLERR,
                   "Fix bsem/nve2d: particle {} moves {:.6g} m in one step at step {} (|v| = "
                   "{:.6g} m/s, |omega| = {:.6g} rad/s, dt = {:.6g} s): 2 s = {:.6g} m > a_min/2 "
                   "= {:.6g} m, so a collision may overlap by more than the sphero-radius; "
                   "reduce the timestep below {:.6g} s (warned once per run)",
                   (long long) info[0], disp_out.value, update->ntimestep, info[1], info[2],
                   update->dt, s2, 0.5 * amin, dt_warn);
}

void FixBsemNVE2D::final_integrate()
{
  // the displacement check started after this step's drift
  if (disp_req != MPI_REQUEST_NULL) finish_displacement_check();
  pending = true;
  if (!may_defer()) complete_kick();
}

template <bool DAMPED> void FixBsemNVE2D::second_half()
{
  double **v = atom->v, **f = atom->f;
  double **omega = atom->omega, **torque = atom->torque;
  double *rmass = atom->rmass;
  const int *mask = atom->mask;
  const int *sh = fshape->shape_vector();
  const int nlocal = atom->nlocal;
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    // I = fshape->inertia(i): rmass times the shape's inertia per mass
    half_kick<DAMPED>(rmass[i], rmass[i] * fshape->shape(sh[i]).inertia_per_mass, v[i], omega[i],
                      f[i], torque[i][2]);
  }
}
