/* avatar: the project's command-line tool, one binary with subcommands.
 *
 * Offline work lives here (building libraries, training models, building
 * controllers, synthesis, load tests); the daemon is avatard. Every command
 * is a cmd_*.c file listed in commands.c's table, and documents itself with
 * --help. This file is only the entry point, so that tests link the rest.
 */
#include "cli.h"

int main(int argc, char **argv)
{
    return cli_main(argc, argv);
}
