# Firmware targets on the C fixed-point library (firmware/src) and the protocol (firmware/protocol).
#   make -C firmware/targets [BUILD=dir] stm32f4 qemu   ARM builds (ELF + size report)
#   make -C firmware/targets [BUILD=dir] host-test       the application's state machine on the host
#   make -C firmware/targets [BUILD=dir] hal-test        the STM32 register layer on a fake register block
BUILD ?= build
FW := ..
CROSS := arm-none-eabi-
ARCH := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
CWARN := -std=gnu99 -Wall -Wextra -Werror
INC := -Iapp -I$(FW)/protocol -I$(FW)/include -Istm32f4
LIB_SRC := $(wildcard $(FW)/src/*.c)
APP_SRC := app/app.c app/clutch.c app/chain.c $(FW)/protocol/mract_proto.c $(LIB_SRC)
ARM_FLAGS := $(ARCH) -O2 $(CWARN) -ffunction-sections -fdata-sections $(INC)
LD_FLAGS := -Tstm32f4/stm32f407ve.ld -nostartfiles --specs=nano.specs -Wl,--gc-sections

.PHONY: stm32f4 qemu host-test host-test-racy hal-test
stm32f4: $(BUILD)/stm32f4.elf
qemu: $(BUILD)/qemu.elf
host-test: $(BUILD)/test_app
# the race test's negative control: the same test with the critical sections compiled out
host-test-racy: $(BUILD)/test_app_racy
hal-test: $(BUILD)/test_hal

$(BUILD)/stm32f4.elf: stm32f4/startup.c stm32f4/hal_stm32f4.c stm32f4/main.c $(APP_SRC) $(wildcard */*.h)
	@mkdir -p $(BUILD)
	$(CROSS)gcc $(ARM_FLAGS) $(filter %.c,$^) $(LD_FLAGS) -o $@
	$(CROSS)size $@

$(BUILD)/qemu.elf: stm32f4/startup.c qemu/hal_qemu.c qemu/main.c $(APP_SRC) $(wildcard */*.h)
	@mkdir -p $(BUILD)
	$(CROSS)gcc $(ARM_FLAGS) -DAPP_LOCKSTEP=1 -DAPP_TEST_COMMANDS=1 $(filter %.c,$^) $(LD_FLAGS) -o $@
	$(CROSS)size $@

$(BUILD)/test_app: test_app.c check.h app/app.c app/clutch.c $(FW)/protocol/mract_proto.c $(wildcard */*.h)
	@mkdir -p $(BUILD)
	cc $(CWARN) -O1 -g -fsanitize=address,undefined -fno-sanitize-recover=all $(INC) -DAPP_LOCKSTEP=1 \
		-DAPP_RACE_HOOK=1 $(filter %.c,$^) -o $@

$(BUILD)/test_app_racy: test_app.c check.h app/app.c app/clutch.c $(FW)/protocol/mract_proto.c $(wildcard */*.h)
	@mkdir -p $(BUILD)
	cc $(CWARN) -O1 -g $(INC) -DAPP_LOCKSTEP=1 -DAPP_RACE_HOOK=1 -DAPP_NO_CRITICAL=1 $(filter %.c,$^) -o $@

# hal_stm32f4.c unchanged, its registers a table in the test (MRACT_FAKE_REGS), with the real
# application, protocol, chains and library behind it
$(BUILD)/test_hal: stm32f4/test_hal.c check.h stm32f4/hal_stm32f4.c $(APP_SRC) $(wildcard */*.h)
	@mkdir -p $(BUILD)
	cc $(CWARN) -O1 -g -fsanitize=address,undefined -fno-sanitize-recover=all $(INC) -DMRACT_FAKE_REGS=1 \
		$(filter %.c,$^) -o $@
