from sb3_hrlmg.qlearning.qlearning import QLearning, TabularPolicy, maze_cell_index

__all__ = ["QLearning", "TabularPolicy", "maze_cell_index"]
