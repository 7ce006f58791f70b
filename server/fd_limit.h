/* fd_limit: raising the process's open-file limit for many sockets.
 *
 * libwebsockets sizes its fd → connection table from this limit. Given
 * fd_limit_per_thread below it, lws instead finds the connection of every
 * ready socket by a linear scan of the whole table (wsi_from_fd, "slow fds
 * handling"): 5-7% of the CPU of the daemon and of the load tool at 700
 * connections. So both raise the soft limit to what they need and leave
 * fd_limit_per_thread unset.
 */
#ifndef AVD_FD_LIMIT_H
#define AVD_FD_LIMIT_H

/* Raises the soft RLIMIT_NOFILE to at least `need` if the hard limit lets
 * it; returns the soft limit now in force (0 if unknown). */
unsigned long avd_fd_limit_raise(unsigned long need);

#endif
