"""UART byte layer against a terminal model (cocotb); the frame layer is tested with the board top.

Every byte value and 10,000 bytes in all at 8 clks per bit (the divider is a parameter, the logic
is the same: a fast baud keeps the run short); the board's 434 clks per bit (115200 baud at
50 MHz) runs a shorter sequence.
"""

import pytest

from mract.fpga import sim


@pytest.mark.parametrize("cpb", [8, 434])
def test_uart_tx_sends_every_byte_on_bit_boundaries(cpb):
    sim.run("uart_tx", ["uart_tx"], "uart_tx.tb_uart_tx", parameters={"CLKS_PER_BIT": cpb},
            env={"MRACT_UART_BYTES": "10000" if cpb < 100 else "24"})


@pytest.mark.parametrize("cpb", [8, 434])
def test_uart_rx_receives_with_2_percent_baud_error_and_flags_framing(cpb):
    sim.run("uart_rx", ["uart_rx"], "uart_rx.tb_uart_rx", parameters={"CLKS_PER_BIT": cpb},
            env={"MRACT_UART_BYTES": "10000" if cpb < 100 else "24"})


def test_telemetry_ack_and_stats_frames_decode_with_the_python_codec():
    sim.run("reply_tx", sim.MODULES["reply_tx"], "reply_tx.tb_reply_tx",
            parameters={"CLKS_PER_BIT": 16})


def test_proto_tx_matches_the_shared_frame_vectors_byte_for_byte():
    sim.run("proto_tx", sim.MODULES["proto_tx"], "proto_tx.tb_proto_tx")


def test_proto_rx_matches_the_shared_receiver_vectors():
    sim.run("proto_rx", sim.MODULES["proto_rx"], "proto_rx.tb_proto_rx")
