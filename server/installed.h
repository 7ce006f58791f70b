/* installed: where an installed avatard finds its config.
 *
 * The source tree's avatard (BUILD/server/avatard) runs the embedded default
 * with paths into the checkout (config.c). An installed one (`meson install`)
 * has no checkout: with no --config it reads the reference config installed
 * in SYSCONFDIR/avatar/avatard.json, found from its own place (the path from
 * BINDIR to it is compiled in), so a tree installed under DESTDIR, or moved
 * with its prefix, runs as it is.
 */
#ifndef AVD_INSTALLED_H
#define AVD_INSTALLED_H

/* The installed config for this executable, malloc'd; NULL when this is the
 * build tree's avatard or no installed config is there. */
char *avd_installed_config(void);

#endif
