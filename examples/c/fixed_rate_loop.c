/* The paper scenario (S-curve, T = 0.1 s, N = 5, the default settings) closed on the simulated
 * plant through the C API, printing each step's inputs as "u k u_L u_R status".
 * The same file runs on the host (linked with the host's libddmpc_ffi.a) and on a Cortex-M7
 * in QEMU (arm-none-eabi-gcc, newlib's semihosting: see scripts/capi.sh). */
#include <stdio.h>

#include "ddmpc.h"

static int check(DdmpcError e, const char *what) {
    if (e != DDMPC_OK) {
        char msg[DDMPC_MESSAGE_CAPACITY + 1];
        ddmpc_last_error_message(msg, sizeof msg);
        printf("error %d in %s: %s\n", (int)e, what, msg);
    }
    return e != DDMPC_OK;
}

int main(void) {
    DdmpcSettings settings;
    DdmpcRobotParams params;
    DdmpcTrajectory path = {.kind = DDMPC_TRAJECTORY_S_CURVE};
    DdmpcController *ctrl = NULL;
    DdmpcPlant *plant = NULL;
    if (check(ddmpc_settings_default(&settings), "settings") ||
        check(ddmpc_robot_params_default(&params), "params") ||
        check(ddmpc_create(&settings, &params, &path, &ctrl), "create") ||
        check(ddmpc_plant_create(&params, settings.T, 1e-3, &plant), "plant"))
        return 1;
    size_t n_steps = 0, y_len = 0;
    double x[DDMPC_STATE_LEN];
    if (check(ddmpc_dimensions(ctrl, &n_steps, &y_len), "dimensions") ||
        check(ddmpc_reference_state(ctrl, 0, x), "reference_state"))
        return 1;
    int fallbacks = 0;
    for (size_t k = 0; k < n_steps; k++) {
        double u[2];
        int status = 0;
        if (check(ddmpc_prepare(ctrl, k), "prepare") ||
            check(ddmpc_step(ctrl, k, x, DDMPC_STATE_LEN, u, &status), "step") ||
            check(ddmpc_plant_advance(plant, x, u, NULL), "advance"))
            return 1;
        fallbacks += status > DDMPC_STEP_ALMOST_SOLVED;
        printf("u %u %.17g %.17g %s\n", (unsigned)k, u[0], u[1], ddmpc_step_status_name(status));
    }
    /* a bad call: an error code and its message, no crash */
    double u[2];
    DdmpcError e = ddmpc_step(ctrl, 0, x, 3, u, NULL);
    char msg[64];
    ddmpc_last_error_message(msg, sizeof msg);
    printf("short y: error %d: %s\n", (int)e, msg);
    ddmpc_plant_destroy(plant);
    ddmpc_destroy(ctrl);
    printf("steps %u fallbacks %d\n", (unsigned)n_steps, fallbacks);
    return fallbacks != 0 || e != DDMPC_SHORT_BUFFER;
}
