# A leave-out drawn for the run's condition by a seed (mmlang.data.leave_outs.drawn): one held-out
# interaction per test object (any of the condition's actions, any colour its table gives the
# object), each with a constant twin (the same look, another action). Seeds below
# 100 are dev leave-outs (read for model choice), the others test ones (reported only):
#   python train.py experiment=grid/v1_c1_o4_a4 leave_out=drawn leave_out.seed=101
seed: 100
name: drawn_${.seed}
held_out: ${mmlang.leave_out:held_out,${.seed}}
constant: ${mmlang.leave_out:constant,${.seed}}
