"""humotion.pipeline"""
