/* The LAMMPS plugin ABI (LAMMPS manual, "Writing plugins"), declared here because the
   lammps wheel ships no lammpsplugin.h. LAMMPS calls lammpsplugin_init() when it loads
   bsemplugin.so; the plugin fills one lammpsplugin_t per style and hands it to regfunc.
   All strings must be static. */
#ifndef BSEM_LAMMPSPLUGIN_ABI_H
#define BSEM_LAMMPSPLUGIN_ABI_H

#ifdef __cplusplus
extern "C" {
#endif

/* pair, command, ...: creator(LAMMPS *) */
typedef void *(lammpsplugin_factory1)(void *);
/* fix, compute, ...: creator(LAMMPS *, int narg, char **arg) */
typedef void *(lammpsplugin_factory2)(void *, int, char **);

typedef struct {
  const char *version;    // LAMMPS version the plugin was built for, e.g. "22 Jul 2025"
  const char *style;      // "pair", "fix", "compute", "command", ...
  const char *name;       // style name as used in the input
  const char *info;
  const char *author;
  union {
    lammpsplugin_factory1 *v1;
    lammpsplugin_factory2 *v2;
  } creator;
  void *handle;    // the dlopen() handle LAMMPS passed in
} lammpsplugin_t;

typedef void (*lammpsplugin_regfunc)(lammpsplugin_t *, void *);

void lammpsplugin_init(void *lmp, void *handle, void *regfunc);

#ifdef __cplusplus
}
#endif

/* The LAMMPS version the plugin is compiled against (the pinned lammps wheel). */
#define BSEM_LAMMPS_VERSION "22 Jul 2025"
#define BSEM_PLUGIN_VERSION "0.1.0"

#endif
