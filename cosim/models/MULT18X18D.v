// A simulation model of the Lattice ECP5 MULT18X18D, for the configurations fx_mul18.sv
// uses (PECHAIN_ECP5_DSP): A and B each registered on CLK0 or not, the product registered
// on CLK0 or not (REG_OUTPUT), no pipeline register, C and the cascades unused, resets
// held low. P is A * B, signed or unsigned per SIGNEDA/SIGNEDB, low 36 bits. Written for
// this project from the primitive's port and parameter names (Yosys's cells_bb.v) and
// Yosys's own mapping of an inferred multiplier onto it; it is not Lattice's model, which
// is not available here. Used by the tests only, never synthesised.
`timescale 1ns / 1ps
`default_nettype none

module MULT18X18D #(
    parameter REG_INPUTA_CLK = "NONE", parameter REG_INPUTA_CE = "CE0", parameter REG_INPUTA_RST = "RST0",
    parameter REG_INPUTB_CLK = "NONE", parameter REG_INPUTB_CE = "CE0", parameter REG_INPUTB_RST = "RST0",
    parameter REG_INPUTC_CLK = "NONE", parameter REG_INPUTC_CE = "CE0", parameter REG_INPUTC_RST = "RST0",
    parameter REG_PIPELINE_CLK = "NONE", parameter REG_PIPELINE_CE = "CE0", parameter REG_PIPELINE_RST = "RST0",
    parameter REG_OUTPUT_CLK = "NONE", parameter REG_OUTPUT_CE = "CE0", parameter REG_OUTPUT_RST = "RST0",
    parameter CLK0_DIV = "ENABLED", parameter CLK1_DIV = "ENABLED", parameter CLK2_DIV = "ENABLED",
    parameter CLK3_DIV = "ENABLED", parameter HIGHSPEED_CLK = "NONE", parameter GSR = "ENABLED",
    parameter CAS_MATCH_REG = "FALSE", parameter SOURCEB_MODE = "B_SHIFT",
    parameter MULT_BYPASS = "DISABLED", parameter RESETMODE = "SYNC"
) (
    input  wire A0, A1, A2, A3, A4, A5, A6, A7, A8, A9, A10, A11, A12, A13, A14, A15, A16, A17,
    input  wire B0, B1, B2, B3, B4, B5, B6, B7, B8, B9, B10, B11, B12, B13, B14, B15, B16, B17,
    input  wire C0, C1, C2, C3, C4, C5, C6, C7, C8, C9, C10, C11, C12, C13, C14, C15, C16, C17,
    input  wire SIGNEDA, SIGNEDB, SOURCEA, SOURCEB,
    input  wire CLK0, CLK1, CLK2, CLK3, CE0, CE1, CE2, CE3, RST0, RST1, RST2, RST3,
    output wire P0, P1, P2, P3, P4, P5, P6, P7, P8, P9, P10, P11, P12, P13, P14, P15, P16, P17,
    output wire P18, P19, P20, P21, P22, P23, P24, P25, P26, P27, P28, P29, P30, P31, P32, P33,
    output wire P34, P35
);

    initial begin
        if (REG_INPUTA_CLK != "NONE" && REG_INPUTA_CLK != "CLK0") $error("MULT18X18D model: REG_INPUTA_CLK must be NONE or CLK0");
        if (REG_INPUTB_CLK != "NONE" && REG_INPUTB_CLK != "CLK0") $error("MULT18X18D model: REG_INPUTB_CLK must be NONE or CLK0");
        if (REG_OUTPUT_CLK != "NONE" && REG_OUTPUT_CLK != "CLK0") $error("MULT18X18D model: REG_OUTPUT_CLK must be NONE or CLK0");
        if (REG_PIPELINE_CLK != "NONE") $error("MULT18X18D model: no pipeline register");
    end

    wire [17:0] a = {A17, A16, A15, A14, A13, A12, A11, A10, A9, A8, A7, A6, A5, A4, A3, A2, A1, A0};
    wire [17:0] b = {B17, B16, B15, B14, B13, B12, B11, B10, B9, B8, B7, B6, B5, B4, B3, B2, B1, B0};
    wire [3:0]  ce = {CE3, CE2, CE1, CE0};

    function automatic integer ce_index(input [8*4-1:0] name);
        ce_index = name == "CE0" ? 0 : name == "CE1" ? 1 : name == "CE2" ? 2 : 3;
    endfunction

    reg [17:0] a_q, b_q;
    reg [35:0] p_q;
    wire [17:0] ma = (REG_INPUTA_CLK == "CLK0") ? a_q : a;
    wire [17:0] mb = (REG_INPUTB_CLK == "CLK0") ? b_q : b;
    wire signed [18:0] sa = {SIGNEDA & ma[17], ma};
    wire signed [18:0] sb = {SIGNEDB & mb[17], mb};
    wire signed [37:0] full = sa * sb;
    wire [35:0] product = full[35:0];

    always @(posedge CLK0) begin
        if (ce[ce_index(REG_INPUTA_CE)]) a_q <= a;
        if (ce[ce_index(REG_INPUTB_CE)]) b_q <= b;
        if (ce[ce_index(REG_OUTPUT_CE)]) p_q <= product;
    end

    wire [35:0] p = (REG_OUTPUT_CLK == "CLK0") ? p_q : product;
    assign {P35, P34, P33, P32, P31, P30, P29, P28, P27, P26, P25, P24, P23, P22, P21, P20, P19, P18,
            P17, P16, P15, P14, P13, P12, P11, P10, P9, P8, P7, P6, P5, P4, P3, P2, P1, P0} = p;

endmodule

`default_nettype wire
