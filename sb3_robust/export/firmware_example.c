/*
 * firmware_example.c: the control step of an exported QuadTrack-v0 policy, as firmware runs it.
 *
 * At 48 Hz: build the 13-value frame from the state estimate and the target, push it into the
 * 4-frame stack (oldest first, newest last), run the policy, and map its action to motor speeds,
 * held until the next step. Units are SI (m, m/s, rad/s); the contract, with the Crazyflie
 * firmware's own units and orders, is docs/guide/deploy.md. tests/test_export.py flies this file
 * against QuadTrack-v0 and the model's own predict.
 *
 * Build it with the exported pair (python -m sb3_robust.export MODEL --format c):
 *     cc -std=c99 -O2 -Wall -Wextra -Werror -c firmware_example.c policy.c
 * No heap, no libc beyond <stdint.h>; the policy's own file needs tanhf from libm.
 */
#include <stdint.h>

#include "policy.h"

#define FRAME_DIM 13
#define STACK_FRAMES 4
#define CONTROL_HZ 48u
/* gym_quad_adv.crazyflie: HOVER_RPM = sqrt(m g / (4 K_F)), MAX_RPM = sqrt(2.25 m g / (4 K_F)) */
#define HOVER_RPM 14475.809f
#define MAX_RPM 21713.714f

#if POLICY_OBS_DIM != FRAME_DIM * STACK_FRAMES || POLICY_ACTION_DIM != 4
#error "this control step is for a QuadTrack-v0 policy: 4 frames of 13 values in, 4 motor commands out"
#endif

/* The state estimate, in the simulator's frames: world z up, body x forward, y left, z up (FLU). */
typedef struct {
    float position[3];   /* m, world */
    float velocity[3];   /* m/s, world */
    float quaternion[4]; /* w, x, y, z, body to world (the Crazyflie's state_t stores x, y, z, w) */
    float body_rates[3]; /* rad/s, body: roll, pitch, yaw rates (the Crazyflie's gyro is in deg/s) */
} quad_state_t;

/* Where the drone should be now, and how fast that point moves. */
typedef struct {
    float position[3]; /* m, world */
    float velocity[3]; /* m/s, world */
} quad_target_t;

typedef struct {
    float stack[STACK_FRAMES * FRAME_DIM]; /* the policy's observation: oldest frame first */
    int started;                           /* 0 until the first frame of a flight */
    uint32_t last_step;                    /* the 48 Hz step control_due last reported */
} policy_controller_t;

/* Start a flight: the first frame will fill every slot of the stack, as QuadTrack-v0's reset does. */
void controller_reset(policy_controller_t *controller)
{
    controller->started = 0;
    controller->last_step = UINT32_MAX;
}

/* Is a control step due at this tick of a loop_hz main loop (the Crazyflie's runs at 1000 Hz)?
 * 1000 / 48 is not an integer, so the steps fall on ticks floor(k * loop_hz / 48): 48 a second. */
int control_due(policy_controller_t *controller, uint32_t tick, uint32_t loop_hz)
{
    const uint32_t step = (uint32_t)((uint64_t)tick * CONTROL_HZ / loop_hz);
    if (step == controller->last_step) {
        return 0;
    }
    controller->last_step = step;
    return 1;
}

/* x = [e_p, e_v, q, omega]: errors are target minus state; q with w >= 0 (q and -q are one attitude). */
void observation_frame(const quad_state_t *state, const quad_target_t *target, float frame[FRAME_DIM])
{
    const float sign = state->quaternion[0] < 0.0f ? -1.0f : 1.0f;
    for (int i = 0; i < 3; ++i) {
        frame[i] = target->position[i] - state->position[i];
        frame[3 + i] = target->velocity[i] - state->velocity[i];
        frame[10 + i] = state->body_rates[i];
    }
    for (int i = 0; i < 4; ++i) {
        frame[6 + i] = sign * state->quaternion[i];
    }
}

/* Drop the oldest frame, append the newest; the first frame of a flight fills all four slots. */
void push_frame(policy_controller_t *controller, const float frame[FRAME_DIM])
{
    const int first = controller->started ? STACK_FRAMES - 1 : 0;
    if (controller->started) {
        for (int i = 0; i < (STACK_FRAMES - 1) * FRAME_DIM; ++i) {
            controller->stack[i] = controller->stack[i + FRAME_DIM];
        }
    }
    for (int slot = first; slot < STACK_FRAMES; ++slot) {
        for (int i = 0; i < FRAME_DIM; ++i) {
            controller->stack[slot * FRAME_DIM + i] = frame[i];
        }
    }
    controller->started = 1;
}

/* QuadTrack-v0's map: -1 -> 0, 0 -> HOVER_RPM, 1 -> MAX_RPM, linear in between, clipped outside. */
float action_to_rpm(float action)
{
    const float a = action < -1.0f ? -1.0f : (action > 1.0f ? 1.0f : action);
    return a <= 0.0f ? HOVER_RPM * (1.0f + a) : HOVER_RPM + a * (MAX_RPM - HOVER_RPM);
}

/* One 48 Hz step: the motor speeds (RPM, motors 0-3 = the firmware's M1-M4) to hold until the next. */
void control_step(policy_controller_t *controller, const quad_state_t *state, const quad_target_t *target,
                  float rpm[4])
{
    float frame[FRAME_DIM];
    float action[POLICY_ACTION_DIM];
    observation_frame(state, target, frame);
    push_frame(controller, frame);
    policy_forward(controller->stack, action);
    for (int i = 0; i < 4; ++i) {
        rpm[i] = action_to_rpm(action[i]);
    }
}
